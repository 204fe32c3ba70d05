/* gearwatch plot rms: one sensor's acceleration RMS over each planet-pass period against the
 * input speed over that period, with a speed-squared line (its offset by least squares) and
 * the least-squares slope in dB a decade of speed (+40 for speed squared).
 *
 * The window is 1/N carrier revolution, from one crossing of k/N of the tacho's carrier angle
 * to the next: a ring sensor of an ideal rig records a signal periodic in 1/N carrier
 * revolution (docs/theory.md section 4, the mesh line), so the RMS over exactly that period
 * carries no planet-pass ripple and only the speed's change moves it. Two passes over the
 * recording: the tacho alone gives the window boundaries, then the samples are summed into
 * them. A tacho restart (a gap, a lost lock) ends a window without closing it: no window
 * spans a restart. */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../filerun.h"
#include "dsp/kinematics.h"
#include "dsp/tacho.h"
#include "plot.h"

#define CHUNK 4096

/* Window boundaries in stream seconds; NaN separates runs of the tacho (a restart). */
struct bounds {
	double *t;
	size_t n, cap;
};

static int bounds_add(struct bounds *b, double t)
{
	if (b->n == b->cap) {
		size_t cap = b->cap ? 2 * b->cap : 1024;
		double *nt = realloc(b->t, cap * sizeof *nt);

		if (!nt)
			return -ENOMEM;
		b->t = nt;
		b->cap = cap;
	}
	b->t[b->n++] = t;
	return 0;
}

/* The times at which the carrier angle crosses k / N, over the whole recording. */
static int find_bounds(struct gw_filerun *rec, double carrier_per_tacho, int n_planets,
		       struct bounds *b)
{
	struct gw_tacho_opts to;
	struct gw_tacho *t = NULL;
	float *buf = malloc(sizeof *buf * (size_t)(CHUNK * rec->channels));
	const int ch = rec->cfg.tacho.channel;
	uint64_t epoch = UINT64_MAX;
	double next = NAN;
	int st = -ENOMEM;

	if (!buf)
		return -ENOMEM;
	gw_plot_tacho_opts(rec, &to);
	to.ratio = carrier_per_tacho;
	st = gw_tacho_new(&to, &t);
	if (st < 0)
		goto out;
	st = gw_filerun_seek(rec, 0);
	if (st < 0)
		goto out;
	for (;;) {
		const int64_t n = gw_filerun_read(rec, buf, CHUNK);
		double ts, rate;

		if (n <= 0) {
			st = n < 0 ? (int)n : 0;
			break;
		}
		gw_tacho_push(t, buf + ch, (size_t)n, (size_t)rec->channels);
		const double from = gw_tacho_known_from(t);

		if (isnan(from))
			continue;
		if (gw_tacho_epoch(t) != epoch) {
			double revs;

			/* a new run of the angle: the first boundary after its start */
			if (gw_tacho_angle(t, from, &revs, &rate) < 0)
				continue;
			epoch = gw_tacho_epoch(t);
			next = ceil(revs * n_planets) / n_planets;
			if (b->n && !isnan(b->t[b->n - 1]) && (st = bounds_add(b, NAN)) < 0)
				goto out;
		}
		while (gw_tacho_time_at(t, next, &ts, &rate) == 0) {
			if ((st = bounds_add(b, ts)) < 0)
				goto out;
			next += 1.0 / n_planets;
		}
		if (b->n && !isnan(b->t[b->n - 1]))
			gw_tacho_release(t, b->t[b->n - 1]);
	}
out:
	gw_tacho_free(t);
	free(buf);
	return st;
}

/* Sum of squares of the sensor's m/s^2 over each window [t[i], t[i + 1]). */
static int window_rms(struct gw_filerun *rec, int channel, double ms2_per_v,
		      const struct bounds *b, double *rms)
{
	float *buf = malloc(sizeof *buf * (size_t)(CHUNK * rec->channels));
	double *sum = calloc(b->n ? b->n : 1, sizeof *sum);
	size_t *cnt = calloc(b->n ? b->n : 1, sizeof *cnt);
	int64_t pos = 0;
	size_t w = 0;
	int st = -ENOMEM;

	if (!buf || !sum || !cnt)
		goto out;
	st = gw_filerun_seek(rec, 0);
	if (st < 0)
		goto out;
	for (;;) {
		const int64_t n = gw_filerun_read(rec, buf, CHUNK);

		if (n <= 0) {
			st = n < 0 ? (int)n : 0;
			break;
		}
		for (int64_t i = 0; i < n; i++, pos++) {
			const double ts = (double)pos / rec->rate_hz;

			/* the window whose end is after ts (NaN boundaries are passed over) */
			while (w + 1 < b->n && !(b->t[w + 1] > ts))
				w++;
			if (w + 1 >= b->n || !(b->t[w] <= ts))
				continue;
			const double v = buf[i * rec->channels + channel] * ms2_per_v;

			sum[w] += v * v;
			cnt[w]++;
		}
	}
	for (size_t i = 0; i + 1 < b->n; i++)
		rms[i] = cnt[i] ? sqrt(sum[i] / (double)cnt[i]) : NAN;
out:
	free(cnt);
	free(sum);
	free(buf);
	return st;
}

int gw_plot_rms(struct gw_plot *p)
{
	struct gw_filerun *rec = &p->rec;
	const struct gw_sensor_cfg *sens = &rec->cfg.sensor[p->sensor];
	struct gw_kinematics kin;
	struct bounds b = { 0 };
	double *rms = NULL;
	FILE *f, *sc;
	int st = GW_EXIT_FAILURE, r;

	if (!rec->cfg.has_tacho) {
		fprintf(stderr, GW_PLOT_WHO ": %s: rms needs a tacho channel\n", rec->path);
		goto out;
	}
	if (gw_kin_compute(&rec->cfg.gearbox, 1, &kin) < 0 || !(fabs(kin.orders_input.carrier) > 0)) {
		fprintf(stderr, GW_PLOT_WHO ": %s: gearbox geometry is invalid (or the carrier is "
			"held)\n", rec->cfg.path);
		goto out;
	}
	/* carrier revolutions per input revolution, and per tacho-shaft revolution */
	const double carrier_per_input = fabs(kin.orders_input.carrier);
	const double carrier_per_tacho = rec->cfg.tacho.shaft == GW_SHAFT_CARRIER ? 1.0 :
					 carrier_per_input;
	const int np = rec->cfg.gearbox.n_planets;

	r = find_bounds(rec, carrier_per_tacho, np, &b);
	if (r == 0 && b.n > 1) {
		rms = malloc(sizeof *rms * b.n);
		r = rms ? window_rms(rec, sens->channel,
				     GW_PLOT_G_MS2 / (sens->sensitivity_mv_per_g * 1e-3), &b, rms) :
			  -ENOMEM;
	}
	if (r < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: %s\n", rec->path, strerror(-r));
		goto out;
	}
	/* Least squares in (log10 rpm, dB): the free slope (dB a decade; +40 is speed squared)
	 * and the offset of the +40 dB line, so that the picture shows both. */
	double rpm_lo = INFINITY, rpm_hi = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
	size_t windows = 0;

	for (size_t i = 0; rms && i + 1 < b.n; i++) {
		const double dt = b.t[i + 1] - b.t[i];

		if (!(dt > 0) || !(rms[i] > 0))
			continue;
		const double rpm = 60.0 / np / dt / carrier_per_input, x = log10(rpm);
		const double y = 20 * log10(rms[i]);

		windows++;
		rpm_lo = fmin(rpm_lo, rpm);
		rpm_hi = fmax(rpm_hi, rpm);
		sx += x;
		sy += y;
		sxx += x * x;
		sxy += x * y;
	}
	if (!windows) {
		fprintf(stderr, GW_PLOT_WHO ": %s: no whole planet-pass period (1/%d carrier "
			"revolution) with a tacho speed (the tacho must lock: three consistent "
			"pulses)\n", rec->path, np);
		goto out;
	}
	const double nw = (double)windows, var = sxx - sx * sx / nw;
	/* over less than 10 % of speed the slope is the ripple's, not the speed's */
	const bool sloped = rpm_hi > 1.1 * rpm_lo && var > 0;
	const double slope = sloped ? (sxy - sx * sy / nw) / var : NAN;
	char slope_txt[64];

	if (sloped)
		snprintf(slope_txt, sizeof slope_txt, "least-squares slope %+.2f dB a decade of "
			 "speed", slope);
	else
		snprintf(slope_txt, sizeof slope_txt, "no slope (speed range under 10 %%)");
	const double off40 = (sy - 40 * sx) / nw; /* dB at 1 rpm of the +40 dB line */

	if (gw_plot_begin(p))
		goto out;
	f = gw_plot_data(p, "rms.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s: one row per planet-pass period (1/%d carrier revolution); %s "
		   "over %zu periods, %.1f-%.1f rpm: t_start_s t_end_s input_rpm rms_m/s^2 "
		   "level_dB_re_1m/s^2\n", rec->path, sens->name, np, slope_txt, windows, rpm_lo,
		rpm_hi);
	for (size_t i = 0; i + 1 < b.n; i++) {
		const double dt = b.t[i + 1] - b.t[i];

		if (!(dt > 0) || !(rms[i] > 0))
			continue;
		fprintf(f, "%.6f %.6f %.3f %.6e %.3f\n", b.t[i], b.t[i + 1],
			60.0 / np / dt / carrier_per_input, rms[i], 20 * log10(rms[i]));
	}
	fclose(f);
	f = gw_plot_data(p, "speed2.dat");
	if (!f)
		goto out;
	fprintf(f, "# level growing as speed^2 (+40 dB a decade), offset by least squares: "
		   "input_rpm level_dB_re_1m/s^2\n");
	for (int i = 0; i <= 50; i++) {
		const double rpm = rpm_lo * pow(rpm_hi / rpm_lo, i / 50.0);

		fprintf(f, "%.3f %.3f\n", rpm, off40 + 40 * log10(rpm));
	}
	fclose(f);
	sc = p->sc;
	fprintf(sc, "set title %s\n", p->title);
	/* on a logarithmic speed axis the +40 dB a decade line is straight */
	fprintf(sc, "set xlabel 'input speed (rpm, logarithmic)'\n");
	fprintf(sc, "set logscale x\nset xrange [%g:%g]\nset xtics (", rpm_lo / 1.05, rpm_hi * 1.05);
	/* gnuplot labels only the decades of a log axis: 1 to 8 times each decade instead */
	static const double mult[] = { 1, 1.5, 2, 3, 4, 5, 6, 8 };
	const char *sep = "";

	const int dec_lo = (int)floor(log10(rpm_lo / 1.05)), dec_hi = (int)ceil(log10(rpm_hi * 1.05));

	for (int d = dec_lo; d < dec_hi; d++)
		for (size_t m = 0; m < sizeof mult / sizeof mult[0]; m++) {
			fprintf(sc, "%s%g", sep, pow(10, d) * mult[m]);
			sep = ", ";
		}
	fprintf(sc, ")\n");
	fprintf(sc, "set ylabel '%s RMS acceleration (dB re 1 m/s²)'\n", sens->name);
	fprintf(sc, "set key bottom right font ',8' box opaque\n");
	fprintf(sc, "set label 1 '%zu planet-pass periods (1/%d carrier revolution each)%s%s; "
		    "%s' at graph 0.01, graph 0.96 font ',8'\n", windows, np,
		rec->condition[0] ? ", condition " : "", rec->condition, slope_txt);
	fprintf(sc, "plot %s using 3:5 with linespoints pt 7 ps 0.5 lc rgb '#444444' lw 0.8 "
		    "title 'RMS over one planet-pass period', \\\n", gw_gp_file(p->g, "rms.dat"));
	fprintf(sc, "  %s using 1:2 with lines dt 2 lc rgb '#d62728' title 'speed² (+40 dB a "
		    "decade), least squares'\n", gw_gp_file(p->g, "speed2.dat"));
	st = gw_plot_finish(p);
out:
	free(rms);
	free(b.t);
	return st;
}
