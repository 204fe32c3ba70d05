/* gearwatch plot spectrum: the averaged order (or frequency) spectrum of one sensor with the
 * mesh harmonics and the sideband families marked. */
#include <math.h>
#include <stdio.h>

#include "../filerun.h"
#include "dsp/kinematics.h"
#include "plot.h"

static const char *const family_colour[GW_FAMILY_COUNT] = { "#d62728", "#1f77b4", "#2ca02c",
							     "#9467bd" };
static const char *const family_label[GW_FAMILY_COUNT] = {
	"sun fault: m·Zr + k·Zr/Zs + j", "planet fault: m·Zr + k·Zr/Zp",
	"ring fault: m·Zr + k·N", "planet pass: m·Zr + j, N divides m·Zr + j" };

/* Strongest bin within +/- 2 bins of x (spectrum of bin spacing step from 0). */
static double bin_peak(const double *amp, size_t n, double step, double x)
{
	long c = lround(x / step);
	double best = 0;

	for (long i = c - 2; i <= c + 2; i++)
		if (i >= 0 && (size_t)i < n && amp[i] > best)
			best = amp[i];
	return best;
}

int gw_plot_spectrum(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	struct gw_filerun *rec = &p->rec;
	struct gw_filerun_spectrum s;
	struct gw_kinematics kin;
	FILE *f, *sc;
	int st = gw_filerun_spectrum(rec, rec->cfg.sensor[p->sensor].name, NULL, &s);

	if (st)
		goto out;
	st = GW_EXIT_FAILURE;
	if (gw_kin_compute(&rec->cfg.gearbox, s.rpm_mean / 60, &kin) < 0) {
		fprintf(stderr, GW_PLOT_WHO ": %s: gearbox geometry is invalid\n", rec->cfg.path);
		goto out;
	}
	/* x axis: reference orders, or Hz = carrier orders * carrier Hz */
	const double carrier_hz = fabs(kin.carrier_hz);
	const double x_per_carrier = a->frequency ? carrier_hz : s.ref_per_carrier;
	const double *amp = a->frequency ? s.freq_amp : s.amp;
	const size_t n = a->frequency ? s.n_freq : s.n_bins;
	const double step = a->frequency ? s.freq_step_hz : s.order_step;
	double lo = a->order_lo, hi = a->order_hi;

	if (a->frequency) {
		/* --orders is in reference orders; the frequency axis follows it */
		const double hz_per_ref = carrier_hz / s.ref_per_carrier;

		lo *= hz_per_ref;
		hi = (hi > 0 ? hi : s.max_order) * hz_per_ref;
	} else if (!(hi > 0)) {
		hi = s.max_order;
	}
	if (gw_plot_begin(p))
		goto out;
	f = gw_plot_data(p, "spectrum.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s, %zu blocks, %.2f rpm; %s  amplitude_m/s^2\n", rec->path, s.sensor,
		s.blocks, s.rpm_mean, a->frequency ? "frequency_Hz" : "order");
	for (size_t i = 0; i < n; i++) {
		const double x = (double)i * step;

		if (x >= lo && x <= hi && i > 0)
			fprintf(f, "%.6f %.6e\n", x, amp[i] > 1e-12 ? amp[i] : 1e-12);
	}
	fclose(f);
	f = gw_plot_data(p, "mesh.dat");
	if (!f)
		goto out;
	fprintf(f, "# mesh harmonic m, position (%s), carrier order m*Zr, amplitude_m/s^2\n",
		a->frequency ? "Hz" : "reference order");
	for (int m = 1; m <= s.n_mesh; m++) {
		const double co = (double)m * rec->cfg.gearbox.zr, x = co * x_per_carrier;

		fprintf(f, "%d %.6f %.4f %.6e\n", m, x, co,
			a->frequency ? bin_peak(amp, n, step, x) : s.mesh_amp[m - 1]);
	}
	fclose(f);
	for (int fam = 0; fam < GW_FAMILY_COUNT; fam++) {
		char name[40];

		snprintf(name, sizeof name, "family_%s.dat", gw_family_name((enum gw_family)fam));
		f = gw_plot_data(p, name);
		if (!f)
			goto out;
		fprintf(f, "# %s family: position (%s), carrier order, m, k, j, amplitude_m/s^2, "
			   "dB re mesh line, shared (1: within one bin of another family's line)\n",
			gw_family_name((enum gw_family)fam), a->frequency ? "Hz" : "reference order");
		for (size_t i = 0; i < s.fam[fam].n_lines; i++) {
			const struct gw_sideband_line *l = &s.fam[fam].line[i];
			const double x = l->carrier_order * x_per_carrier;
			const double la = a->frequency ? bin_peak(amp, n, step, x) : l->amp;

			fprintf(f, "%.6f %.4f %d %d %d %.6e %.2f %d\n", x, l->carrier_order, l->m,
				l->k, l->j, la > 1e-12 ? la : 1e-12, l->db_re_mesh, l->shared ? 1 : 0);
		}
		fclose(f);
	}
	sc = p->sc;
	fprintf(sc, "set title %s\n", p->title);
	fprintf(sc, "set xlabel '%s'\n", a->frequency ? "frequency (Hz)" :
		s.ref == GW_SHAFT_CARRIER ? "order (carrier revolutions)" :
		"order (input shaft revolutions)");
	fprintf(sc, "set ylabel 'amplitude (m/s², peak)'\n");
	if (!a->linear)
		fprintf(sc, "set logscale y\nset format y '%%g'\n");
	fprintf(sc, "set key below horizontal maxrows 2 font ',8' nobox\n");
	fprintf(sc, "set xrange [%g:%g]\n", lo, hi);
	fprintf(sc, "set label 1 '%s, %.1f rpm, %zu block%s' at graph 0.01, graph 0.96 font ',8'\n",
		s.sensor, s.rpm_mean, s.blocks, s.blocks == 1 ? "" : "s");
	for (int m = 1; m <= s.n_mesh; m++) {
		const double x = (double)m * rec->cfg.gearbox.zr * x_per_carrier;

		if (x < lo || x > hi)
			continue;
		fprintf(sc, "set arrow from %.6f, graph 0 to %.6f, graph 1 nohead dt 2 lc rgb "
			    "'#555555'\n", x, x);
		fprintf(sc, "set label %d '%d×GMF' at %.6f, graph 0.92 offset 0.3,0 font ',8'\n",
			m + 1, m, x);
	}
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#444444' lw 0.8 title '%s'",
		gw_gp_file(p->g, "spectrum.dat"), a->frequency ? "spectrum" : "order spectrum");
	for (int fam = 0; fam < GW_FAMILY_COUNT; fam++) {
		char name[40];

		snprintf(name, sizeof name, "family_%s.dat", gw_family_name((enum gw_family)fam));
		fprintf(sc, ", \\\n  %s using 1:6 with points pt 7 ps 0.6 lc rgb '%s' title '%s'",
			gw_gp_file(p->g, name), family_colour[fam], family_label[fam]);
	}
	fprintf(sc, ", \\\n  %s using 2:4 with points pt 6 ps 1.2 lc rgb 'black' title "
		    "'mesh harmonics m·Zr'\n", gw_gp_file(p->g, "mesh.dat"));
	st = gw_plot_finish(p);
out:
	gw_filerun_spectrum_free(&s);
	return st;
}
