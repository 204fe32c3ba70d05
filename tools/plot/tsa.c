/* gearwatch plot tsa: the carrier synchronous average and the planet-separated averages. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "../filerun.h"
#include "dsp/cot.h"
#include "dsp/kinematics.h"
#include "dsp/tacho.h"
#include "dsp/tsa.h"
#include "plot.h"

int gw_plot_tsa(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	struct gw_filerun *rec = &p->rec;
	struct gw_kinematics kin;
	struct gw_tacho_opts to;
	struct gw_cot_opts co = { 0 };
	struct gw_tacho *t = NULL;
	struct gw_cot *cot = NULL;
	float *buf = NULL, *x = NULL, y[256];
	double *avg = NULL, *planets = NULL, *work = NULL;
	FILE *f, *sc;
	int st = GW_EXIT_FAILURE;
	const struct gw_sensor_cfg *sens = &rec->cfg.sensor[p->sensor];
	const struct gw_gearbox *gb = &rec->cfg.gearbox;
	const int spr = 1024;   /* 1024 per carrier rev: mesh harmonics 1..3 (65..195) and sidebands */
	const double n_rev_cap = a->revs > 0 ? a->revs : 1e9;

	if (!rec->cfg.has_tacho) {
		fprintf(stderr, GW_PLOT_WHO ": %s: no tacho channel in %s or the sidecar\n", rec->path,
			rec->cfg.path);
		goto out;
	}
	gw_kin_compute(gb, 1, &kin);
	gw_plot_tacho_opts(rec, &to);
	/* the carrier is the averaged shaft: carrier revolutions per tacho-shaft revolution */
	to.ratio = rec->cfg.tacho.shaft == GW_SHAFT_CARRIER ? 1 : fabs(kin.orders_input.carrier);
	co.rate_hz = rec->rate_hz;
	co.n_channels = 1;
	co.samples_per_rev = spr;
	co.max_order = 0.4 * spr;
	co.history_s = 30; /* the carrier turns slowly: 3 Hz at 890 rpm */
	size_t cap_revs = (size_t)fmin(n_rev_cap, (double)rec->frames / rec->rate_hz * 100 + 2);
	size_t n_x = 0;

	if (gw_tacho_new(&to, &t) < 0 || gw_cot_new(&co, &cot) < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: cannot track the carrier at %g Hz\n", rec->path,
			rec->rate_hz);
		goto out;
	}
	buf = malloc(sizeof *buf * 4096 * (size_t)rec->channels);
	x = malloc(sizeof *x * (cap_revs + 1) * spr);
	if (!buf || !x)
		goto out;
	uint64_t epoch = gw_cot_epoch(cot);

	for (;;) {
		int64_t n = gw_filerun_read(rec, buf, 4096);
		const int map = sens->channel;

		if (n <= 0)
			break;
		gw_tacho_push(t, buf + rec->cfg.tacho.channel, (size_t)n, (size_t)rec->channels);
		gw_cot_push(cot, buf, (size_t)n, (size_t)rec->channels, &map);
		size_t got;

		while ((got = gw_cot_run(cot, t, y, NULL, sizeof y / sizeof y[0])) > 0) {
			if (gw_cot_epoch(cot) != epoch) {
				/* a restart of the tracking: keep the longest clean stretch only */
				epoch = gw_cot_epoch(cot);
				n_x = 0;
			}
			for (size_t i = 0; i < got && n_x < cap_revs * spr; i++)
				x[n_x++] = y[i] * (float)(GW_PLOT_G_MS2 /
							  (sens->sensitivity_mv_per_g * 1e-3));
		}
		if (n_x >= cap_revs * spr)
			break;
	}
	const size_t n_revs = n_x / spr;
	const int np = gb->n_planets;

	if (n_revs < 2) {
		fprintf(stderr, GW_PLOT_WHO ": %s: %zu carrier revolutions tracked; the average needs 2 "
			"or more\n", rec->path, n_revs);
		goto out;
	}
	const size_t spr_out = 512;  /* per planet (and sun) revolution: 21 per planet tooth */
	/* the carrier angle of sample 0: the tracking starts at 0 at the first tacho pulse. A
	 * carrier tacho pulses at the reference mark (0); an input tacho pulses once per input
	 * turn, so when all shafts start at the reference mark at time 0 (the simulator's
	 * convention; a rig needs a carrier tacho for this) the k-th input pulse is at carrier
	 * angle k Zs / (Zs + Zr), k = round(pulse time x input speed) */
	double carrier0_rev = 0;

	if (rec->cfg.tacho.shaft == GW_SHAFT_INPUT) {
		double t0 = gw_tacho_known_from(t), revs, rate;

		if (isfinite(t0) && gw_tacho_angle(t, t0, &revs, &rate) == 0 && rate > 0) {
			const double input_hz = rate / to.ratio;
			const double k = round(t0 * input_hz);

			carrier0_rev = k * to.ratio - floor(k * to.ratio);
		}
	}
	struct gw_tsa_planet_opts po = {
		.zs = gb->zs, .zp = gb->zp, .zr = gb->zr, .n_planets = np,
		/* planet 1 faces a sensor at angle_deg when the carrier is at angle_deg / 360 */
		.sensor_rev = sens->angle_deg / 360.0 - carrier0_rev, .window_rev = 0,
		.spr_out = spr_out,
	};

	avg = malloc(sizeof *avg * spr);
	planets = malloc(sizeof *planets * spr_out * (size_t)(np + 1));
	work = malloc(sizeof *work * spr_out * (size_t)(np + 1));
	if (!avg || !planets || !work)
		goto out;
	gw_tsa_average(x, spr, n_revs, avg);
	if (gw_tsa_planets(x, spr, n_revs, &po, planets, planets + (size_t)np * spr_out, work) < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: the planet separation refuses %d planets of %d "
			"teeth\n", rec->path, np, gb->zp);
		goto out;
	}
	if (gw_plot_begin(p))
		goto out;
	f = gw_plot_data(p, "tsa.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s: carrier angle_deg, carrier TSA m/s^2 (%zu carrier revolutions)\n",
		rec->path, sens->name, n_revs);
	for (int i = 0; i < spr; i++)
		fprintf(f, "%.4f %.5e\n", 360.0 * i / spr, avg[i]);
	fclose(f);
	f = gw_plot_data(p, "planets.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s: McFadden planet separation (gw_tsa_planets): own angle_deg (of the "
		   "planet, of the sun), planet 1..%d averages m/s^2, sun average m/s^2\n",
		rec->path, sens->name, np);
	for (size_t i = 0; i < spr_out; i++) {
		fprintf(f, "%.4f", 360.0 * (double)i / (double)spr_out);
		for (int k = 0; k <= np; k++)
			fprintf(f, " %.5e", planets[(size_t)k * spr_out + i]);
		fputc('\n', f);
	}
	fclose(f);
	sc = p->sc;
	fprintf(sc, "set multiplot layout %d,1 title %s font ',10'\n", np + 2, p->title);
	fprintf(sc, "set xrange [0:360]\nset xtics 45 format '%%g°'\nunset xlabel\n"
		    "set lmargin 10\nset tmargin 1\nset bmargin 1.5\nset key top right font ',8'\n"
		    "set ylabel 'm/s²' font ',8'\nset ytics font ',7'\n");
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#444444' title 'carrier TSA, %s, %zu "
		    "carrier revs (x: carrier angle)'\n", gw_gp_file(p->g, "tsa.dat"), sens->name, n_revs);
	for (int k = 0; k <= np; k++) {
		char label[64];

		if (k < np)
			snprintf(label, sizeof label, "planet %d (x: planet angle, %d teeth)", k + 1, gb->zp);
		else
			snprintf(label, sizeof label, "sun (x: sun angle, %d teeth)", gb->zs);
		fprintf(sc, "plot %s using 1:%d with lines lc rgb '%s' title '%s'\n",
			gw_gp_file(p->g, "planets.dat"), 2 + k,
			k == np ? "#2ca02c" : k == 0 ? "#d62728" : "#1f77b4", label);
	}
	fprintf(sc, "unset multiplot\n");
	st = gw_plot_finish(p);
out:
	free(avg);
	free(planets);
	free(work);
	free(buf);
	free(x);
	gw_cot_free(cot);
	gw_tacho_free(t);
	return st;
}
