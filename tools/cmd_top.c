/* gearwatch top: a live dashboard of one gearwatchd on a terminal (80x24 and up, tmux-safe).
 *
 * A ZeroMQ SUB socket on the daemon's endpoint takes alarm.<machine>, features.<machine>,
 * levels.<machine> and status.<machine>; stdin is in non-canonical mode so that 'q' quits at once. The screen is
 * the alternate screen, redrawn in place (cursor home, erase to end of line) at most ten
 * times a second, with plain ANSI SGR colours: no terminfo database is needed, and tmux,
 * screen, xterm and the Linux console all understand this subset.
 *
 * The messages are read tolerantly (gearwatch-messages(7) documents their fields): what a
 * message lacks is shown as "-". Per component (sun, each planet, ring) the dashboard shows
 * the sideband-family level of the features (the strongest sensor's "<sensor>.sb_<c>_db",
 * dB re the mesh line), and dB over the healthy baseline: a component's "db_over_baseline"
 * in the alarm message's diagnosis or an over_baseline alarm rule on that family when the
 * daemon gives one, else the family level minus that of the baseline file (the daemon's
 * [baseline] path or --baseline). The levels messages (every [analysis] levels_interval_s)
 * give the speed, the operating state and a line of levels per sensor, so those move every
 * second while the component lines wait for the next analysis block. Sequence numbers per
 * topic count lost messages. */
#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>
#include <zmq.h>

#include "cli.h"
#include "commands.h"
#include "diag/diagnosis.h"
#include "net/protocol.h"

#define WHO "gearwatch top"

static const char usage_text[] =
	"usage: gearwatch top [ENDPOINT] [--config FILE] [--machine NAME] [--baseline FILE]\n"
	"                     [--server-key FILE --client-key FILE]\n\n"
	"Live dashboard of a running gearwatchd: machine, input speed, alarm state in colour, one\n"
	"line per component (sun, each planet, ring) with its sideband-family level in dB re the\n"
	"mesh line and in dB over the healthy baseline, the levels of each sensor (every second:\n"
	"rms, peak, crest, kurtosis, velocity), the operating state, the last alarms, and the\n"
	"data-gap, drop and lost-message counters. Fits 80x24; works in tmux and on the Linux\n"
	"console.\n"
	"Keys: q quits, c clears the alarm list.\n\n"
	"  ENDPOINT           the daemon's publisher (default: [publish] endpoint of the config)\n"
	"  -c, --config FILE  configuration (default: the installed gearwatch.conf, else\n"
	"                     etc/gearwatch.conf of the source tree)\n"
	"  -m, --machine NAME only this machine's topics (default: every machine; the first one\n"
	"                     heard is shown)\n"
	"  -b, --baseline FILE\n"
	"                     healthy baseline, JSON as for gearwatchd's [baseline] path (a\n"
	"                     features message; default: [baseline] path of the config). dB\n"
	"                     over baseline = the family level minus the baseline's, per sensor,\n"
	"                     the highest shown, unless the daemon's alarm rules or diagnosis\n"
	"                     give it\n"
	"  -S, --server-key FILE\n"
	"                     encrypted (CURVE): the daemon's public key (its .pub file from\n"
	"                     gearwatch keygen); needs --client-key\n"
	"  -K, --client-key FILE\n"
	"                     this client's key pair (.key file, mode 0600), listed in the\n"
	"                     daemon's curve_allowed_clients\n"
	"  -h, --help         this text\n\n"
	"States: ok (green), alert (yellow), danger (white on red); grey when nothing came for\n"
	"5 s. Exit status 0 on q, 1 when the baseline cannot be used or the daemon refuses the\n"
	"key, 2 on usage errors (an endpoint libzmq refuses, no terminal).\n";

#define MAX_ALARMS_SHOWN 6
#define MAX_PLANETS 12
#define STALE_S 5.0
#define MAX_LEVEL_SENSORS 4          /* shown; 80x24 keeps room for the alarms */


/* The last levels message's line of one sensor. */
struct level_line {
	char sensor[40];
	double rms, peak, crest, kurtosis, velocity;
};

struct alarm_line {
	char text[192];
	int level;
};

struct dash {
	const char *endpoint;
	char machine[64];
	int n_planets;
	/* latest values, NAN when unknown */
	double rpm, block, latency_s;
	int state;                       /* -1 unknown, 0 ok, 1 alert, 2 danger */
	char state_text[16];
	double fam_db[3];                /* sun, planet, ring: dB re mesh, strongest sensor */
	double over_db[3 + MAX_PLANETS]; /* sun, planet family, ring, planet 1..N */
	double planet_db[MAX_PLANETS];
	char diag[256];
	char opstate[16];                /* operating state: levels and status messages */
	char speed_source[16];           /* tacho, vibration, none: levels and status */
	struct level_line level[MAX_LEVEL_SENSORS];
	int n_level;
	double level_t;                  /* stream time of the last levels message */
	json_t *baseline;                /* features object of the healthy baseline, or NULL */
	json_t *baseline_root;
	bool over_from_daemon[3];        /* the daemon's own figure wins over the baseline file */
	/* counters */
	uint64_t received[GW_TOPIC_COUNT];
	uint64_t lost[GW_TOPIC_COUNT];
	int64_t last_seq[GW_TOPIC_COUNT];
	uint64_t restarts[GW_TOPIC_COUNT];     /* sequence restarts per topic; the most is shown */
	double gaps, dropped_blocks, analysis_dropped, lost_frames, xruns;
	double tacho_missing, tacho_extra, pub_errors;
	char run_state[16];              /* the daemon's: running, stopped ... */
	double last_msg_mono;
	struct alarm_line alarm[MAX_ALARMS_SHOWN];
	int n_alarm;
	int last_alarm_level;            /* of the previous alarm message: repeats are not listed */
	bool dirty;
};

static volatile sig_atomic_t stop_flag, winch_flag;

static void on_signal(int sig)
{
	if (sig == SIGWINCH)
		winch_flag = 1;
	else
		stop_flag = 1;
}

static double mono_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* The level s names, or -1 for none (the dashboard's "nothing heard yet"). */
static int level_of(const char *s)
{
	enum gw_level l;

	return gw_level_parse(s, &l) == 0 ? (int)l : -1;
}

static double num(const json_t *o, const char *key)
{
	const json_t *v = json_object_get(o, key);

	return json_is_number(v) ? json_number_value(v) : NAN;
}

static int component_index(const char *s)
{
	if (!s)
		return -1;
	if (strstr(s, "sun"))
		return 0;
	if (strstr(s, "ring"))
		return 2;
	if (strstr(s, "planet"))
		return 1;
	return -1;
}

/* v at path "a" or "a.b" of m, NAN when absent or not a number. */
static double num_at(const json_t *m, const char *a, const char *b)
{
	const json_t *v = json_object_get(m, a);

	if (b)
		v = json_object_get(v, b);
	return json_is_number(v) ? json_number_value(v) : NAN;
}

static void set_if(double *slot, double v)
{
	if (isfinite(v))
		*slot = v;
}

/* Fields several topics carry: machine, rpm ("rpm": number in status, {"mean"} in
 * features), the alarm state ("alarm_state"; "state" of an alarm message), the block. */
static void take_common(struct dash *d, const json_t *m, enum gw_topic topic)
{
	const char *st = json_string_value(json_object_get(m, topic == GW_TOPIC_ALARM ? "state" :
										  "alarm_state"));

	if (!d->machine[0] && json_is_string(json_object_get(m, "machine")))
		snprintf(d->machine, sizeof d->machine, "%s",
			 json_string_value(json_object_get(m, "machine")));
	set_if(&d->rpm, num(m, "rpm"));
	set_if(&d->rpm, num_at(m, "rpm", "mean"));
	set_if(&d->block, num_at(m, "block", "index"));
	set_if(&d->latency_s, num(m, "latency_ms") * 1e-3);
	set_if(&d->latency_s, num_at(m, "latency_ms", "last") * 1e-3);
	if (level_of(st) >= 0) {
		d->state = level_of(st);
		snprintf(d->state_text, sizeof d->state_text, "%s", st);
	}
	if (topic == GW_TOPIC_STATUS) {
		const char *run = json_string_value(json_object_get(m, "state"));

		if (run)
			snprintf(d->run_state, sizeof d->run_state, "%s", run);
		set_if(&d->gaps, num_at(m, "source", "gaps"));
		set_if(&d->lost_frames, num_at(m, "source", "lost_frames"));
		set_if(&d->xruns, num_at(m, "source", "xruns"));
		set_if(&d->dropped_blocks, num_at(m, "ring", "dropped_blocks"));
		set_if(&d->analysis_dropped, num_at(m, "processing", "dropped_analysis_blocks"));
		set_if(&d->pub_errors, num_at(m, "publish", "errors"));
	}
}

/* The slot of sensor name, a new one while there is room, else NULL. */
static struct level_line *level_slot(struct dash *d, const char *name, size_t len)
{
	for (int i = 0; i < d->n_level; i++)
		if (strlen(d->level[i].sensor) == len && !strncmp(d->level[i].sensor, name, len))
			return &d->level[i];
	if (d->n_level >= MAX_LEVEL_SENSORS || len >= sizeof d->level[0].sensor)
		return NULL;
	struct level_line *l = &d->level[d->n_level++];

	snprintf(l->sensor, sizeof l->sensor, "%.*s", (int)len, name);
	l->rms = l->peak = l->crest = l->kurtosis = l->velocity = NAN;
	return l;
}

static void take_speed_source(struct dash *d, const json_t *m)
{
	const char *src = json_string_value(json_object_get(m, "speed_source"));

	if (src)
		snprintf(d->speed_source, sizeof d->speed_source, "%s", src);
}

/* "<sensor>.<level>": rms, peak, crest, kurtosis, velocity_rms */
static void take_levels(struct dash *d, const json_t *m)
{
	const json_t *lv = json_object_get(m, "levels"), *v;
	const char *k, *op = json_string_value(json_object_get(m, "operating_state"));

	/* the newest speed, unknown included: a stopped shaft must not show the last one */
	d->rpm = num(m, "rpm");
	d->level_t = num(m, "stream_time_s");
	if (op)
		snprintf(d->opstate, sizeof d->opstate, "%s", op);
	take_speed_source(d, m);
	for (void *it = json_object_iter((json_t *)lv); it && (k = json_object_iter_key(it)) &&
	     (v = json_object_iter_value(it)); it = json_object_iter_next((json_t *)lv, it)) {
		const char *dot = strrchr(k, '.');
		struct level_line *l = dot ? level_slot(d, k, (size_t)(dot - k)) : NULL;
		const double x = json_is_number(v) ? json_number_value(v) : NAN;

		if (!l)
			continue;
		if (!strcmp(dot, ".rms"))
			l->rms = x;
		else if (!strcmp(dot, ".peak"))
			l->peak = x;
		else if (!strcmp(dot, ".crest"))
			l->crest = x;
		else if (!strcmp(dot, ".kurtosis"))
			l->kurtosis = x;
		else if (!strcmp(dot, ".velocity_rms"))
			l->velocity = x;
	}
}

static void take_features(struct dash *d, const json_t *m)
{
	const json_t *fs = json_object_get(m, "features"), *v;
	const char *k;
	double best[3] = { NAN, NAN, NAN }, over[3] = { NAN, NAN, NAN };

	set_if(&d->tacho_missing, num(fs, "tacho_missing"));
	set_if(&d->tacho_extra, num(fs, "tacho_extra"));
	for (void *it = json_object_iter((json_t *)fs); it && (k = json_object_iter_key(it)) &&
	     (v = json_object_iter_value(it)); it = json_object_iter_next((json_t *)fs, it)) {
		const char *dot = strchr(k, '.');
		static const char *const fam[3] = { ".sb_sun_db", ".sb_planet_db", ".sb_ring_db" };

		if (!dot || !json_is_number(v))
			continue;
		for (int c = 0; c < 3; c++) {
			const json_t *b = json_object_get(d->baseline, k);
			const double x = json_number_value(v);

			if (strcmp(dot, fam[c]) != 0)
				continue;
			if (!isfinite(best[c]) || x > best[c])
				best[c] = x;
			/* both are dB re the mesh line: their difference is dB over the baseline */
			if (json_is_number(b) && (!isfinite(over[c]) || x - json_number_value(b) > over[c]))
				over[c] = x - json_number_value(b);
		}
		/* per-planet indicators when the daemon publishes them: "<sensor>.planet<N>_db" */
		if (strncmp(dot, ".planet", 7) == 0 && dot[7] >= '1' && dot[7] <= '9') {
			const long p = strtol(dot + 7, NULL, 10);

			if (p >= 1 && p <= MAX_PLANETS && strstr(dot, "_db"))
				d->planet_db[p - 1] = json_number_value(v);
		}
	}
	for (int c = 0; c < 3; c++) {
		if (isfinite(best[c]))
			d->fam_db[c] = best[c];
		if (isfinite(over[c]) && !d->over_from_daemon[c])
			d->over_db[c] = over[c];
	}
}

/* dB over baseline per component: from the diagnosis' faults when it has any, else from
 * over_baseline rules on a family feature. */
static void take_alarm(struct dash *d, const json_t *m)
{
	const json_t *rules = json_object_get(m, "rules"), *x;
	const char *st = json_string_value(json_object_get(m, "state"));
	size_t i;
	char what[96] = "";

	for (i = 0; (x = json_array_get(rules, i)) != NULL; i++) {
		const char *feat = json_string_value(json_object_get(x, "feature"));
		const char *dot = feat ? strchr(feat, '.') : NULL;
		int c = component_index(dot && strstr(dot, ".sb_") ? dot + 4 : NULL);
		const int lv = level_of(json_string_value(json_object_get(x, "level")));

		if (c >= 0 && json_is_true(json_object_get(x, "over_baseline"))) {
			d->over_db[c] = num(x, "value");
			d->over_from_daemon[c] = true;
		}
		if (lv > 0 && !what[0])
			snprintf(what, sizeof what, "%s=%.4g%s", feat ? feat : "?", num(x, "value"),
				 json_is_true(json_object_get(x, "over_baseline")) ? " dB/base" : "");
	}
	/* the diagnosis' faults (alarm JSON "faults", gearwatch-messages(7)): each faulted
	 * component shows the strongest rise of its evidence lines over the baseline */
	const json_t *faults = json_object_get(m, "faults");

	if (json_is_array(faults)) {
		char *at = d->diag;
		size_t left = sizeof d->diag;

		d->diag[0] = '\0';
		for (i = 0; (x = json_array_get(faults, i)) != NULL; i++) {
			const char *name = json_string_value(json_object_get(x, "component"));
			const json_t *ev = json_object_get(x, "evidence"), *e;
			const json_t *planet = json_object_get(x, "planet");
			double db = NAN;
			int c = component_index(name);

			for (size_t k = 0; (e = json_array_get(ev, k)) != NULL; k++)
				if (!(num(e, "db_over_baseline") <= db))
					db = num(e, "db_over_baseline");
			if (c >= 0 && isfinite(db)) {
				d->over_db[c] = db;
				d->over_from_daemon[c] = true;
				if (c == 1 && json_is_integer(planet) && json_integer_value(planet) >= 1 &&
				    json_integer_value(planet) <= MAX_PLANETS)
					d->over_db[3 + json_integer_value(planet) - 1] = db;
			}
			struct gw_diag_fault df;
			char text[128] = "?";

			if (gw_diag_fault_from_json(x, &df) == 0)
				gw_diag_fault_text(&df, text, sizeof text);
			int n = snprintf(at, left, "%s: ", text);

			if (n < 0 || (size_t)n >= left)
				break;
			at += n;
			left -= (size_t)n;
		}
	}
	/* the alarm list: state changes (the daemon repeats a standing alarm), and a standing
	 * alert or danger when top joins */
	const bool change = json_is_true(json_object_get(m, "change"));
	const char *prev = json_string_value(json_object_get(m, "previous"));

	if (level_of(st) >= 0 && (change || (d->last_alarm_level < 0 && level_of(st) > 0))) {
		struct alarm_line *a;
		const char *wall = json_string_value(json_object_get(m, "wall_time"));
		char hms[16] = "--:--:--";

		if (wall && strlen(wall) >= 19)
			snprintf(hms, sizeof hms, "%.8s", wall + 11);
		memmove(&d->alarm[1], &d->alarm[0], sizeof d->alarm[0] * (MAX_ALARMS_SHOWN - 1));
		a = &d->alarm[0];
		a->level = level_of(st);
		snprintf(a->text, sizeof a->text, "%.8s %-6.6s %s%.8s%s%.100s%.50s", hms, st,
			 change && prev ? "(was " : "", change && prev ? prev : "",
			 change && prev ? ") " : "", d->diag[0] ? d->diag : "", what);
		if (d->n_alarm < MAX_ALARMS_SHOWN)
			d->n_alarm++;
	}
	if (level_of(st) >= 0)
		d->last_alarm_level = level_of(st);
}

static void take_message(struct dash *d, const char *topic, size_t topic_len, const char *body,
			 size_t body_len)
{
	json_error_t je;
	json_t *m = json_loadb(body, body_len, 0, &je);
	enum gw_topic t;
	double seq;

	if (!m || gw_topic_parse(topic, topic_len, &t, NULL, NULL) < 0) {
		json_decref(m);
		return;
	}
	/* the first machine heard is the one shown (--machine filters at the socket) */
	if (d->machine[0]) {
		const char *mm = json_string_value(json_object_get(m, "machine"));

		if (mm && strcmp(mm, d->machine) != 0) {
			json_decref(m);
			return;
		}
	}
	seq = num(m, "seq");
	if (isfinite(seq)) {
		const int64_t s = (int64_t)seq;

		if (d->last_seq[t] >= 0 && s > d->last_seq[t] + 1)
			d->lost[t] += (uint64_t)(s - d->last_seq[t] - 1);
		else if (d->last_seq[t] >= 0 && s <= d->last_seq[t])
			d->restarts[t]++;   /* the daemon started again: its sequence restarts */
		d->last_seq[t] = s;
	}
	d->received[t]++;
	take_common(d, m, t);
	if (t == GW_TOPIC_STATUS && json_is_string(json_object_get(m, "operating_state")))
		snprintf(d->opstate, sizeof d->opstate, "%s",
			 json_string_value(json_object_get(m, "operating_state")));
	if (t == GW_TOPIC_STATUS)
		take_speed_source(d, m);
	if (t == GW_TOPIC_FEATURES)
		take_features(d, m);
	else if (t == GW_TOPIC_LEVELS)
		take_levels(d, m);
	else if (t == GW_TOPIC_ALARM)
		take_alarm(d, m);
	d->last_msg_mono = mono_s();
	d->dirty = true;
	json_decref(m);
}

/* ---- drawing ---------------------------------------------------------------------------- */

struct screen {
	char buf[16384];
	size_t len;
	int cols, rows, row, col;
};

static void raw_put(struct screen *s, const char *txt)
{
	size_t n = strlen(txt);

	if (s->len + n < sizeof s->buf) {
		memcpy(s->buf + s->len, txt, n);
		s->len += n;
	}
}

/* Visible text, cut at the terminal width. */
__attribute__((format(printf, 2, 3))) static void put(struct screen *s, const char *fmt, ...)
{
	char tmp[512];
	va_list ap;
	int room = s->cols - s->col;

	va_start(ap, fmt);
	vsnprintf(tmp, sizeof tmp, fmt, ap);
	va_end(ap);
	if (room <= 0)
		return;
	/* count UTF-8 code points, not bytes, against the width */
	size_t i = 0;
	int w = 0;

	while (tmp[i] && w < room) {
		i++;
		while ((tmp[i] & 0xC0) == 0x80)
			i++;
		w++;
	}
	tmp[i] = '\0';
	raw_put(s, tmp);
	s->col += w;
}

static void colour(struct screen *s, int level)
{
	static const char *const sgr[] = { "\033[1;32m", "\033[1;33m", "\033[1;37;41m" };

	raw_put(s, level >= 0 && level <= 2 ? sgr[level] : "\033[2m");
}

static void plain(struct screen *s)
{
	raw_put(s, "\033[0m");
}

static void newline(struct screen *s)
{
	if (s->row >= s->rows - 1)
		return;
	raw_put(s, "\033[0m\033[K\r\n");
	s->row++;
	s->col = 0;
}

/* width columns, signed when over the baseline */
static void put_db(struct screen *s, double v, int width, bool sign)
{
	if (!isfinite(v))
		put(s, "%*s", width, "-");
	else if (sign)
		put(s, "%+*.1f", width, v);
	else
		put(s, "%*.1f", width, v);
}

/* A bar of 0..20 dB over baseline, one cell per 2 dB. */
static void put_bar(struct screen *s, double over)
{
	char bar[64] = "";
	int n;

	if (!isfinite(over))
		return;
	n = over <= 0 ? 0 : over >= 20 ? 10 : (int)(over / 2 + 0.5);
	/* "█" is three bytes of UTF-8 */
	for (int i = 0; i < n; i++)
		memcpy(bar + 3 * i, "█", 4);
	colour(s, over >= 10 ? 2 : over >= 6 ? 1 : 0);
	put(s, " %s", bar);
	plain(s);
}

static void rule(struct screen *s)
{
	char line[256];
	int n = s->cols < (int)sizeof line - 1 ? s->cols : (int)sizeof line - 1;

	memset(line, '-', (size_t)n);
	line[n] = '\0';
	raw_put(s, "\033[2m");
	put(s, "%s", line);
	newline(s);
}

static uint64_t max_of(const uint64_t v[GW_TOPIC_COUNT])
{
	uint64_t m = v[0];

	for (int i = 1; i < GW_TOPIC_COUNT; i++)
		if (v[i] > m)
			m = v[i];
	return m;
}

static uint64_t sum_of(const uint64_t v[GW_TOPIC_COUNT])
{
	uint64_t n = 0;

	for (int i = 0; i < GW_TOPIC_COUNT; i++)
		n += v[i];
	return n;
}

/* A level of width columns with 4 significant digits, "-" when unknown. */
static void put_level(struct screen *s, double v, int width)
{
	if (isfinite(v))
		put(s, " %*.4g", width - 1, v);
	else
		put(s, " %*s", width - 1, "-");
}

/* A counter, or "-" before the daemon has reported it. */
static const char *count_text(double v, char buf[24])
{
	if (isfinite(v))
		snprintf(buf, 24, "%.0f", v);
	else
		snprintf(buf, 24, "-");
	return buf;
}

static void draw(struct dash *d, int cols, int rows)
{
	char cnt[7][24];
	struct screen *s = calloc(1, sizeof *s);
	const double age = d->last_msg_mono > 0 ? mono_s() - d->last_msg_mono : INFINITY;
	const bool stale = !(age < STALE_S);
	char clock[16];
	time_t now = time(NULL);
	struct tm tm;

	if (!s)
		return;
	s->cols = cols < 20 ? 20 : cols;
	s->rows = rows < 5 ? 5 : rows;
	localtime_r(&now, &tm);
	strftime(clock, sizeof clock, "%H:%M:%S", &tm);
	raw_put(s, "\033[H");
	raw_put(s, "\033[1m");
	put(s, "gearwatch top");
	plain(s);
	put(s, "  %-.50s", d->endpoint);
	put(s, "%*s", s->cols - s->col - 9 > 0 ? s->cols - s->col - 9 : 0, "");
	put(s, " %s", clock);
	newline(s);
	put(s, "machine ");
	raw_put(s, "\033[1m");
	put(s, "%-12s", d->machine[0] ? d->machine : "(waiting)");
	plain(s);
	put(s, " state ");
	colour(s, stale ? -1 : d->state);
	put(s, " %-6s ", d->state >= 0 ? d->state_text : "-");
	plain(s);
	if (isfinite(d->rpm))
		put(s, "  rpm %7.1f", d->rpm);
	else
		put(s, "  rpm %7s", "-");
	if (d->opstate[0])
		put(s, " %s", d->opstate);
	/* the tacho is the normal case; any other source is worth the room on the line */
	if (d->speed_source[0] && strcmp(d->speed_source, "tacho") != 0)
		put(s, " (speed from %s)", d->speed_source);
	if (isfinite(d->block))
		put(s, "  block %.0f", d->block);
	if (d->run_state[0])
		put(s, "  %s", d->run_state);
	if (!isfinite(age))
		put(s, "  no message yet");
	else if (stale)
		put(s, "  silent %.0f s", age);
	else
		put(s, "  %.1f s ago", age);
	newline(s);
	rule(s);
	raw_put(s, "\033[1m");
	put(s, "%-18s %14s %16s", "component", "dB re mesh", "dB over base");
	plain(s);
	newline(s);
	static const char *const cname[3] = { "sun", "planets (family)", "ring" };

	for (int c = 0; c < 3; c++) {
		put(s, "%-18s ", cname[c]);
		put_db(s, d->fam_db[c], 14, false);
		put(s, " ");
		put_db(s, d->over_db[c], 16, true);
		put_bar(s, d->over_db[c]);
		newline(s);
		if (c == 1) {
			for (int p = 0; p < d->n_planets && p < MAX_PLANETS; p++) {
				put(s, "  planet %-9d ", p + 1);
				put_db(s, d->planet_db[p], 14, false);
				put(s, " ");
				put_db(s, d->over_db[3 + p], 16, true);
				put_bar(s, d->over_db[3 + p]);
				newline(s);
			}
		}
	}
	rule(s);
	raw_put(s, "\033[1m");
	put(s, "%-18s %9s %9s %7s %8s %9s", "levels", "rms m/s2", "peak", "crest", "kurt",
	    "vel mm/s");
	plain(s);
	if (isfinite(d->level_t))
		put(s, "  t %.1f s", d->level_t);
	newline(s);
	if (d->n_level == 0) {
		put(s, "  (none yet)");
		newline(s);
	}
	for (int i = 0; i < d->n_level; i++) {
		const struct level_line *l = &d->level[i];

		put(s, "%-18.18s", l->sensor);
		put_level(s, l->rms, 10);
		put_level(s, l->peak, 10);
		put_level(s, l->crest, 8);
		put_level(s, l->kurtosis, 9);
		put_level(s, l->velocity, 10);
		newline(s);
	}
	rule(s);
	raw_put(s, "\033[1m");
	put(s, "last alarms");
	plain(s);
	newline(s);
	/* what is left of the screen after the three footer lines */
	int room = s->rows - s->row - 4;

	if (d->n_alarm == 0) {
		put(s, "  (none)");
		newline(s);
	}
	for (int i = 0; i < d->n_alarm && i < room; i++) {
		colour(s, d->alarm[i].level);
		put(s, " %s", d->alarm[i].text);
		plain(s);
		newline(s);
	}
	while (s->row < s->rows - 4)
		newline(s);
	rule(s);
	put(s, "msgs features %llu levels %llu status %llu alarm %llu  lost %llu  restarts %llu",
	    (unsigned long long)d->received[GW_TOPIC_FEATURES],
	    (unsigned long long)d->received[GW_TOPIC_LEVELS],
	    (unsigned long long)d->received[GW_TOPIC_STATUS],
	    (unsigned long long)d->received[GW_TOPIC_ALARM],
	    (unsigned long long)sum_of(d->lost), (unsigned long long)max_of(d->restarts));
	newline(s);
	put(s, "data gaps %s  lost frames %s  xruns %s  dropped blocks %s+%s  tacho -%s +%s",
	    count_text(d->gaps, cnt[0]), count_text(d->lost_frames, cnt[1]), count_text(d->xruns, cnt[2]),
	    count_text(d->dropped_blocks, cnt[3]), count_text(d->analysis_dropped, cnt[4]),
	    count_text(d->tacho_missing, cnt[5]), count_text(d->tacho_extra, cnt[6]));
	newline(s);
	raw_put(s, "\033[7m");
	put(s, " q quit  c clear alarms ");
	plain(s);
	raw_put(s, "\033[K\033[J");
	if (write(STDOUT_FILENO, s->buf, s->len) < 0) {
		/* a closed terminal: the loop ends on the next read of stdin */
	}
	free(s);
	d->dirty = false;
}

static void term_size(int *cols, int *rows)
{
	struct winsize ws;

	*cols = 80;
	*rows = 24;
	if (ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0 && ws.ws_row > 0) {
		*cols = ws.ws_col;
		*rows = ws.ws_row;
	}
}

static int subscribe(void *sock, const char *machine)
{
	for (int i = 0; i < GW_TOPIC_COUNT; i++) {
		char prefix[128];

		snprintf(prefix, sizeof prefix, "%s.%s", gw_topic_kind(i), machine ? machine : "");
		if (zmq_setsockopt(sock, ZMQ_SUBSCRIBE, prefix, strlen(prefix)) < 0)
			return -1;
	}
	return 0;
}

/* The keys typed: q (or ^C) quits, c clears the alarm list. false when the terminal is gone. */
static bool take_keys(struct dash *d)
{
	char keys[32];
	ssize_t k = read(STDIN_FILENO, keys, sizeof keys);

	if (k == 0)
		return false;
	for (ssize_t i = 0; i < k; i++) {
		if (keys[i] == 'q' || keys[i] == 'Q' || keys[i] == 3 /* ^C */)
			stop_flag = 1;
		if (keys[i] == 'c') {
			d->n_alarm = 0;
			d->dirty = true;
		}
	}
	return true;
}

/* Every queued message, so that the screen is drawn once for a burst. */
static void take_queued(struct dash *d, void *sock)
{
	for (int burst = 0; burst < 1000; burst++) {
		char topic[256], body[1 << 16];
		int more = 0;
		size_t more_len = sizeof more;
		int tl = zmq_recv(sock, topic, sizeof topic - 1, ZMQ_DONTWAIT), bl = -1;

		if (tl < 0)
			break;
		zmq_getsockopt(sock, ZMQ_RCVMORE, &more, &more_len);
		if (more)
			bl = zmq_recv(sock, body, sizeof body, 0);
		/* drain any further parts of a message we do not understand */
		zmq_getsockopt(sock, ZMQ_RCVMORE, &more, &more_len);
		while (more) {
			char junk[64];

			zmq_recv(sock, junk, sizeof junk, 0);
			zmq_getsockopt(sock, ZMQ_RCVMORE, &more, &more_len);
		}
		if (bl > 0 && (size_t)bl <= sizeof body && tl < (int)sizeof topic)
			take_message(d, topic, (size_t)tl, body, (size_t)bl);
	}
}

struct top_args {
	const char *config, *machine, *endpoint, *baseline, *server_key, *client_key;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct top_args *a)
{
	static const struct option options[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "machine", required_argument, NULL, 'm' },
		{ "baseline", required_argument, NULL, 'b' },
		{ "server-key", required_argument, NULL, 'S' },
		{ "client-key", required_argument, NULL, 'K' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int opt;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "c:m:b:S:K:h", options)) != -1) {
		switch (opt) {
		case 'b':
			a->baseline = optarg;
			break;
		case 'c':
			a->config = optarg;
			break;
		case 'm':
			a->machine = optarg;
			break;
		case 'S':
			a->server_key = optarg;
			break;
		case 'K':
			a->client_key = optarg;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (argc - optind > 1)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind + 1]);
	if (optind < argc)
		a->endpoint = argv[optind];
	if (!isatty(STDIN_FILENO) || !isatty(STDOUT_FILENO)) {
		fprintf(stderr, WHO ": needs a terminal on stdin and stdout (for a log of the "
			"messages use gearwatch subscribe)\n");
		return GW_EXIT_USAGE;
	}
	return -1;
}

/* Everything unknown, and the healthy baseline (--baseline, else the config's) read.
 * 0, or 1 with the message printed. */
static int dash_init(struct dash *d, const struct gw_config *cfg, const struct top_args *a,
		     const char *endpoint)
{
	const char *baseline = a->baseline;

	d->endpoint = endpoint;
	d->n_planets = cfg->gearbox.n_planets;
	d->rpm = d->block = d->latency_s = d->level_t = NAN;
	d->gaps = d->dropped_blocks = d->analysis_dropped = d->lost_frames = d->xruns = NAN;
	d->tacho_missing = d->tacho_extra = d->pub_errors = NAN;
	d->state = -1;
	d->last_alarm_level = -1;
	for (int i = 0; i < 3; i++)
		d->fam_db[i] = NAN;
	for (int i = 0; i < 3 + MAX_PLANETS; i++)
		d->over_db[i] = NAN;
	for (int i = 0; i < MAX_PLANETS; i++)
		d->planet_db[i] = NAN;
	for (int i = 0; i < GW_TOPIC_COUNT; i++)
		d->last_seq[i] = -1;
	if (a->machine)
		snprintf(d->machine, sizeof d->machine, "%s", a->machine);
	if (!baseline && cfg->baseline_path[0])
		baseline = cfg->baseline_path;
	if (baseline) {
		json_error_t je;

		if (gw_cli_check_input(baseline))
			return GW_EXIT_FAILURE;
		d->baseline_root = json_load_file(baseline, 0, &je);
		if (!d->baseline_root) {
			fprintf(stderr, WHO ": %s:%d: %s\n", baseline, je.line, je.text);
			return GW_EXIT_FAILURE;
		}
		d->baseline = json_object_get(d->baseline_root, "features");
		if (!json_is_object(d->baseline))
			d->baseline = d->baseline_root;
	}
	return GW_EXIT_OK;
}

/* The dashboard until q, a signal, a lost terminal or a refused key (its cause in refused).
 * The exit status. */
static int show(struct dash *d, void *sock, void *mon, bool curve, char *refused, size_t size)
{
	struct termios saved, raw;
	bool term_set = false;
	int st = GW_EXIT_FAILURE, cols, rows;
	struct sigaction sa = { .sa_handler = on_signal };

	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGHUP, &sa, NULL);
	sigaction(SIGWINCH, &sa, NULL);
	if (tcgetattr(STDIN_FILENO, &saved) == 0) {
		raw = saved;
		raw.c_lflag &= (tcflag_t) ~(ICANON | ECHO);
		raw.c_cc[VMIN] = 0;
		raw.c_cc[VTIME] = 0;
		term_set = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
	}
	/* alternate screen, cursor hidden */
	if (write(STDOUT_FILENO, "\033[?1049h\033[?25l\033[2J", 18) < 0)
		goto restore;
	term_size(&cols, &rows);
	draw(d, cols, rows);
	double last_draw = mono_s();

	st = GW_EXIT_OK; /* from here on, only a failing zmq_poll makes the exit status non-zero */
	while (!stop_flag) {
		zmq_pollitem_t items[3] = {
			{ .socket = sock, .events = ZMQ_POLLIN },
			{ .fd = STDIN_FILENO, .events = ZMQ_POLLIN },
			{ .socket = mon, .events = ZMQ_POLLIN },
		};
		int n = zmq_poll(items, mon ? 3 : 2, 250);

		if (n < 0 && zmq_errno() != EINTR) {
			st = GW_EXIT_FAILURE;
			break;
		}
		/* a refused key is not retried by libzmq: say so rather than show nothing */
		if (n > 0 && mon && (items[2].revents & ZMQ_POLLIN) &&
		    gw_cli_handshake_failed(mon, curve, refused, size) != 2)
			refused[0] = '\0';
		if (refused[0])
			break;
		if (n > 0 && (items[1].revents & ZMQ_POLLIN) && !take_keys(d))
			break;    /* the terminal is gone */
		take_queued(d, sock);
		if (winch_flag) {
			winch_flag = 0;
			term_size(&cols, &rows);
			if (write(STDOUT_FILENO, "\033[2J", 4) < 0)
				break;
			d->dirty = true;
		}
		/* redraw on news (at most 10/s) and every second for the clock and the age */
		const double now = mono_s();

		if ((d->dirty && now - last_draw >= 0.1) || now - last_draw >= 1.0) {
			draw(d, cols, rows);
			last_draw = now;
		}
	}
restore:
	if (write(STDOUT_FILENO, "\033[0m\033[?25h\033[?1049l", 19) < 0)
		st = st ? st : GW_EXIT_FAILURE;
	if (term_set)
		tcsetattr(STDIN_FILENO, TCSANOW, &saved);
	return st;
}

static int run(const struct top_args *a)
{
	struct gw_config *cfg = NULL;
	struct dash *d = NULL;
	void *ctx = NULL, *sock = NULL, *mon = NULL;
	char refused[512] = "";
	const char *endpoint;
	int st = GW_EXIT_FAILURE;

	cfg = calloc(1, sizeof *cfg);
	d = calloc(1, sizeof *d);
	if (!cfg || !d)
		goto out;
	st = gw_cli_load_config(a->config, cfg);
	if (st)
		goto out;
	st = GW_EXIT_FAILURE;
	endpoint = a->endpoint ? a->endpoint : cfg->publish.endpoint;
	if (dash_init(d, cfg, a, endpoint))
		goto out;

	ctx = zmq_ctx_new();
	sock = ctx ? zmq_socket(ctx, ZMQ_SUB) : NULL;
	if (sock)
		zmq_setsockopt(sock, ZMQ_LINGER, &(int){ 0 }, sizeof(int));
	if (sock) {
		st = gw_cli_curve_client(sock, a->server_key, a->client_key, WHO);
		if (st)
			goto out;
		st = GW_EXIT_FAILURE;
		mon = gw_cli_handshake_monitor(ctx, sock);
	}
	if (!sock || subscribe(sock, a->machine) < 0) {
		fprintf(stderr, WHO ": cannot open a ZeroMQ socket: %s\n", zmq_strerror(zmq_errno()));
		goto out;
	}
	/* libzmq connects in the background: what fails here is the endpoint itself, as for
	 * gearwatch subscribe */
	if (zmq_connect(sock, endpoint) < 0) {
		fprintf(stderr, WHO ": %s: cannot connect: %s\n", endpoint, zmq_strerror(zmq_errno()));
		st = GW_EXIT_USAGE;
		goto out;
	}
	st = show(d, sock, mon, a->server_key != NULL, refused, sizeof refused);
	if (refused[0]) {
		fprintf(stderr, WHO ": %s\n", refused);
		st = GW_EXIT_FAILURE;
	}
out:
	if (mon)
		zmq_close(mon);
	if (sock)
		zmq_close(sock);
	if (ctx)
		zmq_ctx_term(ctx);
	if (d)
		json_decref(d->baseline_root);
	free(cfg);
	free(d);
	return st;
}

int gw_cmd_top(int argc, char **argv)
{
	struct top_args a = { 0 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
