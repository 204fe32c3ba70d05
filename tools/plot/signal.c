/* gearwatch plot signal: the time signal of one sensor with the fault periods marked. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../filerun.h"
#include "dsp/kinematics.h"
#include "dsp/tacho.h"
#include "plot.h"

/* Input shaft Hz over [t0, t1] from the tacho channel through the project's tacho. */
static int tacho_input_hz(struct gw_filerun *rec, double t0, double t1, double *input_hz)
{
	struct gw_tacho_opts to;
	struct gw_tacho *t = NULL;
	struct gw_kinematics kin;
	const int ch = rec->cfg.tacho.channel;
	const int64_t chunk = 4096;
	float *buf = malloc(sizeof *buf * (size_t)(chunk * rec->channels));
	int64_t pos = 0;
	double r0, r1, rate;
	int st = -EAGAIN;

	if (!buf)
		return -ENOMEM;
	gw_plot_tacho_opts(rec, &to);
	if (gw_tacho_new(&to, &t) < 0)
		goto out;
	gw_filerun_seek(rec, 0);
	/* a few seconds beyond the window so that the angle is known over all of it */
	while ((double)pos / rec->rate_hz < t1 + 3) {
		int64_t n = gw_filerun_read(rec, buf, chunk);

		if (n <= 0)
			break;
		gw_tacho_push(t, buf + ch, (size_t)n, (size_t)rec->channels);
		pos += n;
	}
	double from = gw_tacho_known_from(t), until = gw_tacho_known_until(t);

	if (!(until > from))
		goto out;
	if (t0 < from)
		t0 = from;
	if (t1 > until)
		t1 = until;
	if (!(t1 > t0) || gw_tacho_angle(t, t0, &r0, &rate) < 0 || gw_tacho_angle(t, t1, &r1, &rate) < 0)
		goto out;
	gw_kin_compute(&rec->cfg.gearbox, 1, &kin);
	/* tacho-shaft rev/s -> input Hz */
	*input_hz = (r1 - r0) / (t1 - t0);
	if (rec->cfg.tacho.shaft == GW_SHAFT_CARRIER)
		*input_hz /= fabs(kin.orders_input.carrier);
	st = 0;
out:
	gw_tacho_free(t);
	free(buf);
	return st;
}

int gw_plot_signal(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	struct gw_filerun *rec = &p->rec;
	struct gw_kinematics kin;
	float *buf = NULL;
	double input_hz = 0;
	FILE *f, *sc;
	int st = GW_EXIT_FAILURE;
	const struct gw_sensor_cfg *sens = &rec->cfg.sensor[p->sensor];
	const double dur_s = (double)rec->frames / rec->rate_hz;

	if (a->from_s >= dur_s) {
		fprintf(stderr, GW_PLOT_WHO ": --from %g: %s lasts %.3f s\n", a->from_s, rec->path,
			dur_s);
		st = GW_EXIT_USAGE;
		goto out;
	}
	const int64_t f0 = (int64_t)(a->from_s * rec->rate_hz);
	int64_t nf = (int64_t)(a->duration_s * rec->rate_hz);

	if (f0 + nf > rec->frames)
		nf = rec->frames - f0;
	if (!rec->cfg.has_tacho ||
	    tacho_input_hz(rec, a->from_s, a->from_s + (double)nf / rec->rate_hz, &input_hz) < 0 ||
	    gw_kin_compute(&rec->cfg.gearbox, input_hz, &kin) < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: no tacho speed over %g..%g s (the tacho must lock: "
			"three consistent pulses)\n", rec->path, a->from_s, a->from_s + a->duration_s);
		goto out;
	}
	unsigned faults = a->faults;

	if (!a->faults_given) {
		faults = 0;
		if (strstr(rec->condition, "crack") || strstr(rec->condition, "sun") ||
		    strstr(rec->condition, "both"))
			faults |= GW_PLOT_FAULT_SUN;
		if (strstr(rec->condition, "spall") || strstr(rec->condition, "planet") ||
		    strstr(rec->condition, "both"))
			faults |= GW_PLOT_FAULT_PLANET;
		if (!faults)
			faults = GW_PLOT_FAULT_SUN | GW_PLOT_FAULT_PLANET;
	}
	buf = malloc(sizeof *buf * (size_t)(nf * rec->channels));
	if (!buf || gw_filerun_seek(rec, f0) < 0 || gw_filerun_read(rec, buf, nf) != nf) {
		fprintf(stderr, GW_PLOT_WHO ": %s: cannot read %lld frames at %lld\n", rec->path,
			(long long)nf, (long long)f0);
		goto out;
	}
	if (gw_plot_begin(p))
		goto out;
	f = gw_plot_data(p, "signal.dat");
	if (!f)
		goto out;
	const double ms2_per_v = GW_PLOT_G_MS2 / (sens->sensitivity_mv_per_g * 1e-3);
	int64_t ipeak = 0;

	fprintf(f, "# %s %s: time_s acceleration_m/s^2 (input %.3f rpm)\n", rec->path, sens->name,
		input_hz * 60);
	for (int64_t i = 0; i < nf; i++) {
		const double v = buf[i * rec->channels + sens->channel] * ms2_per_v;

		fprintf(f, "%.6f %.5e\n", a->from_s + (double)i / rec->rate_hz, v);
		if (fabs(v) > fabs(buf[ipeak * rec->channels + sens->channel] * ms2_per_v))
			ipeak = i;
	}
	fclose(f);
	static const struct { unsigned bit; const char *name, *label, *colour; } fl[] = {
		{ GW_PLOT_FAULT_SUN, "sun", "sun fault period Zs/(N·fm)", "#d62728" },
		{ GW_PLOT_FAULT_PLANET, "planet", "planet fault period Zp/fm", "#1f77b4" },
		{ GW_PLOT_FAULT_RING, "ring", "ring fault, planet pass 1/(N·fc)", "#2ca02c" },
	};
	const double hz[3] = { kin.sun_fault_hz, kin.planet_fault_hz, kin.ring_fault_hz };

	sc = p->sc;
	for (int k = 0; k < 3; k++) {
		char name[32];

		if (!(faults & fl[k].bit))
			continue;
		snprintf(name, sizeof name, "period_%s.dat", fl[k].name);
		f = gw_plot_data(p, name);
		if (!f)
			goto out;
		/* the marks are anchored at the strongest sample of the window, where the impact of
		 * a local fault is most likely, and repeat every fault period both ways */
		const double period = 1 / hz[k], t_peak = a->from_s + (double)ipeak / rec->rate_hz;
		const double t_end = a->from_s + (double)nf / rec->rate_hz;

		fprintf(f, "# %s fault period %.6f s (%.4f Hz at %.3f rpm): mark times_s\n",
			fl[k].name, period, hz[k], input_hz * 60);
		/* times as first + i * period: a running sum would drift by a rounding per mark */
		const double first = t_peak - floor((t_peak - a->from_s) / period) * period;

		for (long i = 0; first + (double)i * period <= t_end; i++)
			fprintf(f, "%.6f\n", first + (double)i * period);
		fclose(f);
	}
	fprintf(sc, "set title %s\n", p->title);
	fprintf(sc, "set xlabel 'time (s)'\nset ylabel '%s acceleration (m/s²)'\n", sens->name);
	fprintf(sc, "set label 1 '%.1f rpm%s%s' at graph 0.01, graph 0.96 font ',8'\n",
		input_hz * 60, rec->condition[0] ? ", condition " : "", rec->condition);
	fprintf(sc, "set xrange [%g:%g]\nset offsets 0, 0, graph 0.08, graph 0.08\n", a->from_s,
		a->from_s + (double)nf / rec->rate_hz);
	/* the period marks run on y2 = [0:1], the full height */
	fprintf(sc, "set y2range [0:1]\nunset y2tics\n");
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#444444' lw 0.6 title 'signal'",
		gw_gp_file(p->g, "signal.dat"));
	for (int k = 0; k < 3; k++) {
		char name[32];

		if (!(faults & fl[k].bit))
			continue;
		snprintf(name, sizeof name, "period_%s.dat", fl[k].name);
		fprintf(sc, ", \\\n  %s using 1:(0):(0):(1) axes x1y2 with vectors nohead dt 2 "
			    "lc rgb '%s' title '%s'", gw_gp_file(p->g, name), fl[k].colour, fl[k].label);
	}
	fprintf(sc, "\n");
	st = gw_plot_finish(p);
out:
	free(buf);
	return st;
}
