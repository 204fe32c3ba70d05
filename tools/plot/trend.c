/* gearwatch plot trend: features and alarm state over time, from the daemon's event log or a
 * subscriber's capture. */
#define _GNU_SOURCE /* strptime, timegm */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "net/protocol.h"
#include "plot.h"

/* Seconds of a message: its wall clock (wall_time_ms of the header, or the ISO 8601
 * wall_time of an event-log line), or with stream the daemon's stream time. NAN if none. */
static double message_time(const json_t *m, bool stream)
{
	const json_t *t = json_object_get(m, "wall_time_ms");
	const char *iso = json_string_value(json_object_get(m, "wall_time"));
	struct tm tm = { 0 };
	double frac = 0;

	if (stream) {
		t = json_object_get(m, "stream_time_s");
		if (!json_is_number(t))
			t = json_object_get(json_object_get(m, "status"), "stream_time_s");
		return json_is_number(t) ? json_number_value(t) : NAN;
	}
	if (json_is_number(t))
		return json_number_value(t) * 1e-3;
	if (!iso)
		return NAN;
	const char *rest = strptime(iso, "%Y-%m-%dT%H:%M:%S", &tm);

	if (!rest)
		return NAN;
	if (*rest == '.')
		frac = strtod(rest, NULL);
	return (double)timegm(&tm) + frac;
}

/* The alarm state a line carries: alarm_state (features, status), the state of an alarm
 * message or event, the status of a start / stop event. */
static const char *message_state(const json_t *m)
{
	const char *s = json_string_value(json_object_get(m, "alarm_state"));
	const char *topic = json_string_value(json_object_get(m, "topic"));
	const char *event = json_string_value(json_object_get(m, "event"));
	enum gw_topic kind;

	if (s)
		return s;
	if ((topic && gw_topic_parse(topic, strlen(topic), &kind, NULL, NULL) == 0 &&
	     kind == GW_TOPIC_ALARM) || (event && strcmp(event, "alarm") == 0))
		return json_string_value(json_object_get(m, "state"));
	return json_string_value(json_object_get(json_object_get(m, "status"), "alarm_state"));
}

/* The level s names, or -1 for none. */
static int level_of(const char *s)
{
	enum gw_level l;

	return gw_level_parse(s, &l) == 0 ? (int)l : -1;
}

/* The value of feature name in message m: its "features" object when it has one (features
 * messages), else, with rules_values (an input without features messages, e.g. the event
 * log), an alarm rule whose name or feature it is: the rule's value is what it compares, dB
 * over baseline for an over_baseline rule. The rule also gives the thresholds. */
static bool message_value(const json_t *m, const char *name, bool rules_values, double *v,
			  double *alert, double *danger)
{
	const json_t *fs = json_object_get(m, "features"), *rules = json_object_get(m, "rules");
	const json_t *x;
	bool found = false;
	size_t i;

	x = json_object_get(fs, name);
	if (json_is_number(x)) {
		*v = json_number_value(x);
		found = true;
	}
	for (i = 0; (x = json_array_get(rules, i)) != NULL; i++) {
		const char *an = json_string_value(json_object_get(x, "alarm"));
		const char *fn = json_string_value(json_object_get(x, "feature"));
		const json_t *val = json_object_get(x, "value");

		if ((!an || strcmp(an, name) != 0) && (!fn || strcmp(fn, name) != 0))
			continue;
		*alert = json_number_value(json_object_get(x, "alert"));
		*danger = json_number_value(json_object_get(x, "danger"));
		if (!fs && rules_values && json_is_number(val)) {
			*v = json_number_value(val);
			found = true;
		}
	}
	return found;
}

int gw_plot_trend(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	FILE *in = p->in, *sf = NULL, *df[GW_PLOT_MAX_TREND] = { 0 }, *sc;
	const char *feat[GW_PLOT_MAX_TREND];
	char *owned[GW_PLOT_MAX_TREND] = { 0 }, q[600], line[1 << 16];
	double alert[GW_PLOT_MAX_TREND], danger[GW_PLOT_MAX_TREND];
	double t0 = NAN, t_last = 0, seg_from = 0;
	int nf = a->n_features, st = GW_EXIT_FAILURE, last_level = -1;
	bool rules_values = true;
	size_t n_points[GW_PLOT_MAX_TREND] = { 0 }, n_msgs = 0, n_state = 0;
	long lineno = 0;

	for (int i = 0; i < nf; i++)
		feat[i] = a->feature[i];
	for (int i = 0; i < GW_PLOT_MAX_TREND; i++)
		alert[i] = danger[i] = NAN;
	/* a first pass: are there features messages (then the values come from them only), and
	 * by default the alarm rules' names, else the family levels, as the series */
	{
		while (fgets(line, sizeof line, in)) {
			json_t *m = json_loads(line, 0, NULL);
			const json_t *x, *fs;
			size_t i;

			if (json_is_object(json_object_get(m, "features")))
				rules_values = false;
			if (a->n_features) {
				json_decref(m);
				continue;
			}

			for (i = 0; (x = json_array_get(json_object_get(m, "rules"), i)) != NULL; i++) {
				const char *fn = json_string_value(json_object_get(x, "feature"));
				bool dup = false;

				for (int j = 0; j < nf && fn; j++)
					dup |= strcmp(owned[j], fn) == 0;
				if (fn && !dup && nf < GW_PLOT_MAX_TREND) {
					owned[nf] = strdup(fn);
					if (owned[nf])
						feat[nf] = owned[nf], nf++;
				}
			}
			fs = json_object_get(m, "features");
			for (void *it = json_object_iter((json_t *)fs); it;
			     it = json_object_iter_next((json_t *)fs, it)) {
				const char *k = json_object_iter_key(it);
				bool dup = false;

				if (!k || !strstr(k, ".sb_") || !strstr(k, "_db") || strstr(k, "_tsa_") ||
				    strstr(k, "_excl_"))
					continue;
				for (int j = 0; j < nf; j++)
					dup |= strcmp(owned[j], k) == 0;
				if (!dup && nf < GW_PLOT_MAX_TREND) {
					owned[nf] = strdup(k);
					if (owned[nf])
						feat[nf] = owned[nf], nf++;
				}
			}
			json_decref(m);
		}
		rewind(in);
	}
	if (nf == 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: no alarm rules and no sb_*_db features in any line; "
			"name one with --feature\n", a->input);
		goto out;
	}
	if (gw_plot_begin(p))
		goto out;
	sf = gw_plot_data(p, "state.dat");
	if (!sf)
		goto out;
	fprintf(sf, "# alarm state segments: from_s to_s (from the first message) state (0 ok, "
		    "1 alert, 2 danger)\n");
	for (int i = 0; i < nf; i++) {
		char name[32];

		snprintf(name, sizeof name, "trend_%d.dat", i);
		df[i] = gw_plot_data(p, name);
		if (!df[i])
			goto out;
		fprintf(df[i], "# %s: time_s value\n", feat[i]);
	}
	while (fgets(line, sizeof line, in)) {
		json_error_t je;
		json_t *m;
		double t;

		lineno++;
		if (line[strspn(line, " \t\r\n")] == '\0')
			continue;
		m = json_loads(line, 0, &je);
		if (!m) {
			fprintf(stderr, GW_PLOT_WHO ": %s:%ld: not a JSON line: %s\n", a->input, lineno,
				je.text);
			goto out;
		}
		t = message_time(m, a->stream_time);
		if (isfinite(t)) {
			const char *lvl = message_state(m);
			int l;

			if (!isfinite(t0))
				t0 = t;
			t_last = t - t0;
			n_msgs++;
			for (int i = 0; i < nf; i++) {
				double v = NAN, al = NAN, dg = NAN;

				const bool has = message_value(m, feat[i], rules_values, &v, &al, &dg);

				if (isfinite(al))
					alert[i] = al, danger[i] = dg;
				if (!has || !isfinite(v))
					continue;
				fprintf(df[i], "%.3f %.6g\n", t - t0, v);
				n_points[i]++;
			}
			l = level_of(lvl);
			if (l >= 0) {
				/* a segment ends where the state changes */
				if (l != last_level && last_level >= 0)
					fprintf(sf, "%.3f %.3f %d\n", seg_from, t - t0, last_level);
				if (l != last_level)
					seg_from = t - t0;
				last_level = l;
				n_state++;
			}
		}
		json_decref(m);
	}
	if (last_level >= 0)
		fprintf(sf, "%.3f %.3f %d\n", seg_from, t_last, last_level);
	fclose(sf);
	sf = NULL;
	for (int i = 0; i < nf; i++) {
		fclose(df[i]);
		df[i] = NULL;
	}
	if (n_msgs == 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: no line with a time (wall_time_ms, wall_time%s)\n",
			a->input, a->stream_time ? " or stream_time_s" : "");
		goto out;
	}
	sc = p->sc;
	fprintf(sc, "set multiplot title %s font ',10'\n", p->title);
	fprintf(sc, "set lmargin 10\nset rmargin 3\nset xrange [0:%g]\n", t_last > 0 ? t_last : 1);
	fprintf(sc, "set origin 0,0.28\nset size 1,0.66\nset format x ''\nset ylabel 'value'\n"
		    "set key outside bottom center horizontal font ',8'\n");
	fprintf(sc, "plot ");
	int drawn = 0;

	for (int i = 0; i < nf; i++) {
		char name[32];

		snprintf(name, sizeof name, "trend_%d.dat", i);
		if (n_points[i] == 0)
			continue;
		fprintf(sc, "%s%s using 1:2 with linespoints pt 7 ps 0.4 lw 1.2 title %s",
			drawn++ ? ", \\\n  " : "", gw_gp_file(p->g, name),
			gw_gp_quote(feat[i], q, sizeof q));
		if (isfinite(alert[i]))
			fprintf(sc, ", \\\n  %.6g with lines dt 2 lc rgb '#e0a000' title 'alert %s', "
				    "%.6g with lines dt 2 lc rgb '#d62728' title 'danger'",
				alert[i], feat[i], danger[i]);
	}
	if (!drawn)
		fprintf(sc, "NaN title 'no values of the chosen features'");
	fprintf(sc, "\nunset key\nset origin 0,0.02\nset size 1,0.28\nset format x '%%g'\n"
		    "set xlabel 'time (s)'\nset ylabel 'state'\nset yrange [-0.5:2.5]\n"
		    "set ytics ('ok' 0, 'alert' 1, 'danger' 2)\n");
	if (n_state)
		fprintf(sc, "set palette defined (0 '#2ca02c', 1 '#e0a000', 2 '#d62728')\n"
			    "set cbrange [0:2]\nunset colorbox\n"
			    "plot %s using (($1+$2)/2):3:(($2-$1)/2):(0.3):3 with boxxyerror "
			    "fs solid 1 noborder lc palette\n",
			gw_gp_file(p->g, "state.dat"));
	else
		fprintf(sc, "set label 5 'no state in the input' at graph 0.4, graph 0.5\n"
			    "plot NaN notitle\n");
	fprintf(sc, "unset multiplot\n");
	st = gw_plot_finish(p);
out:
	if (sf)
		fclose(sf);
	for (int i = 0; i < GW_PLOT_MAX_TREND; i++) {
		if (df[i])
			fclose(df[i]);
		free(owned[i]);
	}
	return st;
}
