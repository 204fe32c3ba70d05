/* gearwatch plot ordermap: order against input speed over a run-up. */
#include <math.h>
#include <stdio.h>

#include "../filerun.h"
#include "dsp/kinematics.h"
#include "plot.h"

struct map_acc {
	FILE *f;
	double lo, hi, order_step, max_db_amp;
	size_t rows, cols;
	double rpm_min, rpm_max;
};

static void on_map_row(const struct gw_analysis_map_row *row, void *user)
{
	struct map_acc *m = user;
	size_t cols = 0;

	/* the colour scale needs the maximum first; store linear amplitude, scale in gnuplot */
	m->order_step = row->order_step;
	for (size_t i = 1; i < row->n_bins; i++) {
		const double o = (double)i * row->order_step;

		if (o < m->lo || (m->hi > 0 && o > m->hi))
			continue;
		fprintf(m->f, "%.3f %.5f %.6e\n", row->rpm, o, row->amp[i] > 1e-12 ? row->amp[i] : 1e-12);
		if (row->amp[i] > m->max_db_amp)
			m->max_db_amp = row->amp[i];
		cols++;
	}
	fputc('\n', m->f);
	if (m->rows == 0 || row->rpm < m->rpm_min)
		m->rpm_min = row->rpm;
	if (m->rows == 0 || row->rpm > m->rpm_max)
		m->rpm_max = row->rpm;
	m->cols = cols;
	m->rows++;
}

int gw_plot_ordermap(struct gw_plot *p)
{
	const struct gw_plot_args *a = p->a;
	struct gw_filerun *rec = &p->rec;
	struct gw_analysis_opts o;
	struct gw_kinematics kin;
	struct map_acc m = { 0 };
	FILE *sc;
	int st = GW_EXIT_FAILURE;

	if (a->sensor && p->sensor != 0)
		fprintf(stderr, GW_PLOT_WHO ": note: the order map is of the first sensor, %s\n",
			rec->cfg.sensor[0].name);
	gw_kin_compute(&rec->cfg.gearbox, 1, &kin);
	gw_analysis_opts_default(&o, &rec->cfg.analysis);
	/* a row per carrier revolution by default: order resolution 1 (the mesh line and the
	 * planet-pass comb stay apart), a row every 0.34 s at 890 rpm */
	const double ref_per_carrier = o.ref == GW_SHAFT_CARRIER ? 1 : fabs(kin.orders_input.carrier);

	o.map_revs = a->map_revs / ref_per_carrier;
	o.on_map = on_map_row;
	o.on_result = NULL;
	o.user = &m;
	m.lo = a->order_lo;
	m.hi = a->order_hi;
	if (gw_plot_begin(p))
		goto out;
	m.f = gw_plot_data(p, "ordermap.dat");
	if (!m.f)
		goto out;
	fprintf(m.f, "# %s %s: input_rpm order amplitude_m/s^2 (one block per map row)\n", rec->path,
		rec->cfg.sensor[0].name);
	st = gw_filerun_analyse(rec, &o);
	fclose(m.f);
	if (st)
		goto out;
	st = GW_EXIT_FAILURE;
	if (m.rows < 2) {
		fprintf(stderr, GW_PLOT_WHO ": %s: %zu order-map rows (of %g reference revolutions); "
			"a map needs at least 2\n", rec->path, m.rows, o.map_revs);
		goto out;
	}
	sc = p->sc;
	fprintf(sc, "set title %s\n", p->title);
	fprintf(sc, "set view map\nset pm3d map corners2color c1\nunset key\n");
	fprintf(sc, "set xlabel 'order (%s revolutions)'\nset ylabel 'input speed (rpm)'\n",
		o.ref == GW_SHAFT_CARRIER ? "carrier" : "input shaft");
	fprintf(sc, "set cblabel 'dB re the strongest bin'\nset cbrange [-60:0]\n");
	fprintf(sc, "set palette defined (0 '#ffffff', 1 '#fde725', 2 '#35b779', 3 '#31688e', "
		    "4 '#440154')\nset palette negative\n");
	/* a steady recording has one speed: give the rows some height */
	if (m.rpm_max - m.rpm_min < 0.02 * m.rpm_max)
		fprintf(sc, "set yrange [%g:%g]\n", m.rpm_min * 0.98, m.rpm_max * 1.02 + 1);
	else
		fprintf(sc, "set yrange [%g:%g]\n", m.rpm_min, m.rpm_max);
	if (m.hi > 0)
		fprintf(sc, "set xrange [%g:%g]\n", m.lo, m.hi);
	for (int h = 1; h <= o.n_mesh_harmonics; h++) {
		const double x = h * rec->cfg.gearbox.zr * ref_per_carrier;

		if (m.hi > 0 && (x < m.lo || x > m.hi))
			continue;
		fprintf(sc, "set arrow from %.5f, graph 0, graph 1 to %.5f, graph 1, graph 1 nohead "
			    "front dt 2 lc rgb '#d62728'\n", x, x);
		fprintf(sc, "set label %d '%d×GMF' at %.5f, graph 1.02, graph 1 front font ',8' "
			    "tc rgb '#d62728'\n", h, h, x);
	}
	fprintf(sc, "splot %s using 2:1:(20*log10($3/%.6e)) with pm3d\n",
		gw_gp_file(p->g, "ordermap.dat"), m.max_db_amp);
	st = gw_plot_finish(p);
out:
	return st;
}
