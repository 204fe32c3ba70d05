/* gearwatch plot: the pictures a gear engineer looks at, drawn by gnuplot from numbers the
 * project's own C computes (filerun.h runs common/dsp/analysis.h over a recording; plot_gp.h
 * writes the data files and the script). One function per kind. */
#define _GNU_SOURCE /* strptime, timegm */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "commands.h"
#include "dsp/cot.h"
#include "dsp/kinematics.h"
#include "dsp/tacho.h"
#include "dsp/tsa.h"
#include "filerun.h"
#include "net/protocol.h"
#include "plot_gp.h"

#define WHO "gearwatch plot"
#define G_MS2 9.80665

static const char usage_text[] =
	"usage: gearwatch plot KIND INPUT -o OUT.png [OPTIONS]\n\n"
	"Draw one picture with gnuplot (pngcairo). INPUT is a recording (WAV with its sidecar\n"
	"JSON, as `gearwatch simulate` writes) for spectrum, ordermap, signal and tsa; the CSV of\n"
	"`gearwatch simulate --tvms` for tvms; the daemon's event log (events.jsonl) or the\n"
	"output of `gearwatch subscribe --json` for trend. The numbers are computed by the\n"
	"project's analysis (the daemon's code); --data DIR keeps them with the gnuplot script.\n\n"
	"kinds:\n"
	"  spectrum   averaged order spectrum (--frequency: frequency spectrum) of one sensor,\n"
	"             mesh harmonics and the sun, planet, ring and planet-pass sideband families\n"
	"             marked at the lines that survive the planet phasing (DOMAIN.md section 3)\n"
	"  ordermap   order vs input rpm of a run-up (colour: dB re the map's strongest bin)\n"
	"  tvms       each mesh's stiffness over time, defect drops marked\n"
	"  signal     time signal of one sensor, fault periods marked from the tacho speed\n"
	"  tsa        carrier synchronous average, and McFadden's planet-separated averages\n"
	"             (one per planet over its own revolution, one for the sun)\n"
	"  trend      features and alarm state over time\n\n"
	"options:\n"
	"  -o, --output OUT.png   the picture (required)\n"
	"  -c, --config FILE      configuration (default: the installed gearwatch.conf, else\n"
	"                         etc/gearwatch.conf of the source tree); a recording's sidecar\n"
	"                         replaces its sensors and tacho\n"
	"  -s, --size WxH         pixels (default 1000x600)\n"
	"  -d, --data DIR         write and keep the data files and plot.gp in DIR\n"
	"  -S, --sensor NAME      accelerometer (default: the first)\n"
	"      --orders LO:HI     spectrum, ordermap: order range shown (reference orders;\n"
	"                         default 0 to the analysed maximum)\n"
	"      --frequency        spectrum: frequency spectrum in Hz instead of orders\n"
	"      --linear           spectrum: linear amplitude axis (default logarithmic)\n"
	"      --from S           signal, tvms: start time in seconds (default 0)\n"
	"      --duration S       signal, tvms: seconds shown (default 0.5)\n"
	"      --fault LIST       signal: sun,planet,ring or all (default from the sidecar's\n"
	"                         condition: crack -> sun, spall -> planet, else sun,planet)\n"
	"      --map-revs R       ordermap: carrier revolutions per row (default 1: resolution\n"
	"                         1 order, a row every 0.34 s at 890 rpm)\n"
	"      --revs N           tsa: carrier revolutions averaged (default all)\n"
	"  -f, --feature NAME     trend: a feature or alarm to draw (repeatable, up to 8;\n"
	"                         default the alarm rules' features, then the sb_*_db ones)\n"
	"      --stream-time      trend: the daemon's stream time on the x axis (default: the\n"
	"                         wall clock; a fast replay spans only a second of it)\n"
	"  -t, --title TEXT       title (default: kind and input)\n"
	"  -h, --help             this text\n\n"
	"Exit status 0, 1 on unreadable input or a gnuplot failure, 2 on usage errors.\n";

#define MAX_TREND 8

struct plot_args {
	const char *kind, *input, *output, *config, *data_dir, *sensor, *title;
	int width, height;
	double order_lo, order_hi;
	bool frequency, linear, stream_time;
	double from_s, duration_s;
	unsigned faults;          /* bit 0 sun, 1 planet, 2 ring */
	bool faults_given;
	double revs, map_revs;
	const char *feature[MAX_TREND];
	int n_features;
};

enum { FAULT_SUN = 1, FAULT_PLANET = 2, FAULT_RING = 4 };

static int parse_faults(const char *s, unsigned *out)
{
	char buf[64], *save = NULL;
	unsigned f = 0;

	snprintf(buf, sizeof buf, "%s", s);
	for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
		if (strcmp(t, "sun") == 0)
			f |= FAULT_SUN;
		else if (strcmp(t, "planet") == 0)
			f |= FAULT_PLANET;
		else if (strcmp(t, "ring") == 0)
			f |= FAULT_RING;
		else if (strcmp(t, "all") == 0)
			f |= FAULT_SUN | FAULT_PLANET | FAULT_RING;
		else
			return -EINVAL;
	}
	*out = f;
	return f ? 0 : -EINVAL;
}

static int parse_range(const char *s, double *lo, double *hi)
{
	char buf[64], *colon;

	snprintf(buf, sizeof buf, "%s", s);
	colon = strchr(buf, ':');
	if (!colon)
		return -EINVAL;
	*colon = '\0';
	if (gw_cli_parse_double(buf, lo) < 0 || gw_cli_parse_double(colon + 1, hi) < 0 ||
	    *lo < 0 || *hi <= *lo)
		return -EINVAL;
	return 0;
}

static const char *title_of(const struct plot_args *a, char *buf, size_t size)
{
	const char *base = strrchr(a->input, '/');

	if (a->title)
		return a->title;
	snprintf(buf, size, "%s: %s", a->kind, base ? base + 1 : a->input);
	return buf;
}

/* Common end of every kind: run gnuplot, report, clean up. */
static int finish(struct gw_gp *g)
{
	char err[GW_ERR_MAX];
	int r = gw_gp_run(g, err);

	gw_gp_end(g);
	if (r < 0) {
		fprintf(stderr, WHO ": %s\n", err);
		return 1;
	}
	return 0;
}

static int open_plot(const struct plot_args *a, struct gw_gp **g)
{
	char err[GW_ERR_MAX];

	if (gw_gp_begin(a->output, a->width, a->height, a->data_dir, g, err) < 0) {
		fprintf(stderr, WHO ": %s\n", err);
		return 1;
	}
	return 0;
}

static FILE *data_file(struct gw_gp *g, const char *name)
{
	char err[GW_ERR_MAX];
	FILE *f = gw_gp_data(g, name, err);

	if (!f)
		fprintf(stderr, WHO ": %s\n", err);
	return f;
}

/* ---- spectrum --------------------------------------------------------------------------- */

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

static int plot_spectrum(const struct plot_args *a)
{
	struct gw_filerun rec;
	struct gw_filerun_spectrum s;
	struct gw_kinematics kin;
	struct gw_gp *g = NULL;
	char tbuf[512], q[600];
	FILE *f, *sc;
	int st = gw_filerun_open(a->input, a->config, &rec);

	if (st)
		return st;
	st = gw_filerun_spectrum(&rec, a->sensor, NULL, &s, WHO);
	if (st)
		goto out_rec;
	st = 1;
	if (gw_kin_compute(&rec.cfg.gearbox, s.rpm_mean / 60, &kin) < 0) {
		fprintf(stderr, WHO ": %s: gearbox geometry is invalid\n", rec.cfg.path);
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
	if (open_plot(a, &g))
		goto out;
	f = data_file(g, "spectrum.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s, %zu blocks, %.2f rpm; %s  amplitude_m/s^2\n", rec.path, s.sensor,
		s.blocks, s.rpm_mean, a->frequency ? "frequency_Hz" : "order");
	for (size_t i = 0; i < n; i++) {
		const double x = (double)i * step;

		if (x >= lo && x <= hi && i > 0)
			fprintf(f, "%.6f %.6e\n", x, amp[i] > 1e-12 ? amp[i] : 1e-12);
	}
	fclose(f);
	f = data_file(g, "mesh.dat");
	if (!f)
		goto out;
	fprintf(f, "# mesh harmonic m, position (%s), carrier order m*Zr, amplitude_m/s^2\n",
		a->frequency ? "Hz" : "reference order");
	for (int m = 1; m <= s.n_mesh; m++) {
		const double co = (double)m * rec.cfg.gearbox.zr, x = co * x_per_carrier;

		fprintf(f, "%d %.6f %.4f %.6e\n", m, x, co,
			a->frequency ? bin_peak(amp, n, step, x) : s.mesh_amp[m - 1]);
	}
	fclose(f);
	for (int fam = 0; fam < GW_FAMILY_COUNT; fam++) {
		char name[40];

		snprintf(name, sizeof name, "family_%s.dat", gw_family_name((enum gw_family)fam));
		f = data_file(g, name);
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
	sc = gw_gp_script(g);
	fprintf(sc, "set title %s\n", gw_gp_quote(title_of(a, tbuf, sizeof tbuf), q, sizeof q));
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
		const double x = (double)m * rec.cfg.gearbox.zr * x_per_carrier;

		if (x < lo || x > hi)
			continue;
		fprintf(sc, "set arrow from %.6f, graph 0 to %.6f, graph 1 nohead dt 2 lc rgb "
			    "'#555555'\n", x, x);
		fprintf(sc, "set label %d '%d×GMF' at %.6f, graph 0.92 offset 0.3,0 font ',8'\n",
			m + 1, m, x);
	}
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#444444' lw 0.8 title '%s'",
		gw_gp_file(g, "spectrum.dat"), a->frequency ? "spectrum" : "order spectrum");
	for (int fam = 0; fam < GW_FAMILY_COUNT; fam++) {
		char name[40];

		snprintf(name, sizeof name, "family_%s.dat", gw_family_name((enum gw_family)fam));
		fprintf(sc, ", \\\n  %s using 1:6 with points pt 7 ps 0.6 lc rgb '%s' title '%s'",
			gw_gp_file(g, name), family_colour[fam], family_label[fam]);
	}
	fprintf(sc, ", \\\n  %s using 2:4 with points pt 6 ps 1.2 lc rgb 'black' title "
		    "'mesh harmonics m·Zr'\n", gw_gp_file(g, "mesh.dat"));
	st = finish(g);
	g = NULL;
out:
	gw_gp_end(g);
	gw_filerun_spectrum_free(&s);
out_rec:
	gw_filerun_close(&rec);
	return st;
}

/* ---- ordermap --------------------------------------------------------------------------- */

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

static int plot_ordermap(const struct plot_args *a)
{
	struct gw_filerun rec;
	struct gw_analysis_opts o;
	struct gw_kinematics kin;
	struct map_acc m = { 0 };
	struct gw_gp *g = NULL;
	char tbuf[512], q[600];
	FILE *sc;
	int st = gw_filerun_open(a->input, a->config, &rec);

	if (st)
		return st;
	st = 1;
	if (gw_filerun_sensor(&rec, a->sensor, WHO) < 0) {
		st = 2;
		goto out;
	}
	if (a->sensor && gw_filerun_sensor(&rec, a->sensor, WHO) != 0)
		fprintf(stderr, WHO ": note: the order map is of the first sensor, %s\n",
			rec.cfg.sensor[0].name);
	gw_kin_compute(&rec.cfg.gearbox, 1, &kin);
	gw_analysis_opts_default(&o, &rec.cfg.analysis);
	/* a row per carrier revolution by default: order resolution 1 (the mesh line and the
	 * planet-pass comb stay apart), a row every 0.34 s at 890 rpm */
	const double ref_per_carrier = o.ref == GW_SHAFT_CARRIER ? 1 : fabs(kin.orders_input.carrier);

	o.map_revs = a->map_revs / ref_per_carrier;
	o.on_map = on_map_row;
	o.on_result = NULL;
	o.user = &m;
	m.lo = a->order_lo;
	m.hi = a->order_hi;
	if (open_plot(a, &g))
		goto out;
	m.f = data_file(g, "ordermap.dat");
	if (!m.f)
		goto out;
	fprintf(m.f, "# %s %s: input_rpm order amplitude_m/s^2 (one block per map row)\n", rec.path,
		rec.cfg.sensor[0].name);
	st = gw_filerun_analyse(&rec, &o, WHO);
	fclose(m.f);
	if (st)
		goto out;
	st = 1;
	if (m.rows < 2) {
		fprintf(stderr, WHO ": %s: %zu order-map rows (of %g reference revolutions); a map needs "
			"at least 2\n", rec.path, m.rows, o.map_revs);
		goto out;
	}
	sc = gw_gp_script(g);
	fprintf(sc, "set title %s\n", gw_gp_quote(title_of(a, tbuf, sizeof tbuf), q, sizeof q));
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
		const double x = h * rec.cfg.gearbox.zr * ref_per_carrier;

		if (m.hi > 0 && (x < m.lo || x > m.hi))
			continue;
		fprintf(sc, "set arrow from %.5f, graph 0, graph 1 to %.5f, graph 1, graph 1 nohead "
			    "front dt 2 lc rgb '#d62728'\n", x, x);
		fprintf(sc, "set label %d '%d×GMF' at %.5f, graph 1.02, graph 1 front font ',8' "
			    "tc rgb '#d62728'\n", h, h, x);
	}
	fprintf(sc, "splot %s using 2:1:(20*log10($3/%.6e)) with pm3d\n",
		gw_gp_file(g, "ordermap.dat"), m.max_db_amp);
	st = finish(g);
	g = NULL;
out:
	gw_gp_end(g);
	gw_filerun_close(&rec);
	return st;
}

/* ---- signal ----------------------------------------------------------------------------- */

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
	gw_tacho_opts_default(&to);
	to.rate_hz = rec->rate_hz;
	to.threshold_v = rec->cfg.tacho.threshold_v;
	to.hysteresis_v = rec->cfg.tacho.hysteresis_v;
	to.pulses_per_rev = rec->cfg.tacho.pulses_per_rev;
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

static int plot_signal(const struct plot_args *a)
{
	struct gw_filerun rec;
	struct gw_kinematics kin;
	struct gw_gp *g = NULL;
	float *buf = NULL;
	char tbuf[512], q[600];
	double input_hz = 0;
	FILE *f, *sc;
	int st = gw_filerun_open(a->input, a->config, &rec), idx;

	if (st)
		return st;
	st = 2;
	idx = gw_filerun_sensor(&rec, a->sensor, WHO);
	if (idx < 0)
		goto out;
	st = 1;
	const struct gw_sensor_cfg *sens = &rec.cfg.sensor[idx];
	const double dur_s = (double)rec.frames / rec.rate_hz;

	if (a->from_s >= dur_s) {
		fprintf(stderr, WHO ": --from %g: %s lasts %.3f s\n", a->from_s, rec.path, dur_s);
		st = 2;
		goto out;
	}
	const int64_t f0 = (int64_t)(a->from_s * rec.rate_hz);
	int64_t nf = (int64_t)(a->duration_s * rec.rate_hz);

	if (f0 + nf > rec.frames)
		nf = rec.frames - f0;
	if (!rec.cfg.has_tacho ||
	    tacho_input_hz(&rec, a->from_s, a->from_s + (double)nf / rec.rate_hz, &input_hz) < 0 ||
	    gw_kin_compute(&rec.cfg.gearbox, input_hz, &kin) < 0) {
		fprintf(stderr, WHO ": %s: no tacho speed over %g..%g s (the tacho must lock: three "
			"consistent pulses)\n", rec.path, a->from_s, a->from_s + a->duration_s);
		goto out;
	}
	unsigned faults = a->faults;

	if (!a->faults_given) {
		faults = 0;
		if (strstr(rec.condition, "crack") || strstr(rec.condition, "sun") ||
		    strstr(rec.condition, "both"))
			faults |= FAULT_SUN;
		if (strstr(rec.condition, "spall") || strstr(rec.condition, "planet") ||
		    strstr(rec.condition, "both"))
			faults |= FAULT_PLANET;
		if (!faults)
			faults = FAULT_SUN | FAULT_PLANET;
	}
	buf = malloc(sizeof *buf * (size_t)(nf * rec.channels));
	if (!buf || gw_filerun_seek(&rec, f0) < 0 || gw_filerun_read(&rec, buf, nf) != nf) {
		fprintf(stderr, WHO ": %s: cannot read %lld frames at %lld\n", rec.path,
			(long long)nf, (long long)f0);
		goto out;
	}
	if (open_plot(a, &g))
		goto out;
	f = data_file(g, "signal.dat");
	if (!f)
		goto out;
	const double ms2_per_v = G_MS2 / (sens->sensitivity_mv_per_g * 1e-3);
	int64_t ipeak = 0;

	fprintf(f, "# %s %s: time_s acceleration_m/s^2 (input %.3f rpm)\n", rec.path, sens->name,
		input_hz * 60);
	for (int64_t i = 0; i < nf; i++) {
		const double v = buf[i * rec.channels + sens->channel] * ms2_per_v;

		fprintf(f, "%.6f %.5e\n", a->from_s + (double)i / rec.rate_hz, v);
		if (fabs(v) > fabs(buf[ipeak * rec.channels + sens->channel] * ms2_per_v))
			ipeak = i;
	}
	fclose(f);
	static const struct { unsigned bit; const char *name, *label, *colour; } fl[] = {
		{ FAULT_SUN, "sun", "sun fault period Zs/(N·fm)", "#d62728" },
		{ FAULT_PLANET, "planet", "planet fault period Zp/fm", "#1f77b4" },
		{ FAULT_RING, "ring", "ring fault, planet pass 1/(N·fc)", "#2ca02c" },
	};
	const double hz[3] = { kin.sun_fault_hz, kin.planet_fault_hz, kin.ring_fault_hz };

	sc = gw_gp_script(g);
	for (int k = 0; k < 3; k++) {
		char name[32];

		if (!(faults & fl[k].bit))
			continue;
		snprintf(name, sizeof name, "period_%s.dat", fl[k].name);
		f = data_file(g, name);
		if (!f)
			goto out;
		/* the marks are anchored at the strongest sample of the window, where the impact of
		 * a local fault is most likely, and repeat every fault period both ways */
		const double period = 1 / hz[k], t_peak = a->from_s + (double)ipeak / rec.rate_hz;
		const double t_end = a->from_s + (double)nf / rec.rate_hz;

		fprintf(f, "# %s fault period %.6f s (%.4f Hz at %.3f rpm): mark times_s\n",
			fl[k].name, period, hz[k], input_hz * 60);
		/* times as first + i * period: a running sum would drift by a rounding per mark */
		const double first = t_peak - floor((t_peak - a->from_s) / period) * period;

		for (long i = 0; first + (double)i * period <= t_end; i++)
			fprintf(f, "%.6f\n", first + (double)i * period);
		fclose(f);
	}
	fprintf(sc, "set title %s\n", gw_gp_quote(title_of(a, tbuf, sizeof tbuf), q, sizeof q));
	fprintf(sc, "set xlabel 'time (s)'\nset ylabel '%s acceleration (m/s²)'\n", sens->name);
	fprintf(sc, "set label 1 '%.1f rpm%s%s' at graph 0.01, graph 0.96 font ',8'\n",
		input_hz * 60, rec.condition[0] ? ", condition " : "", rec.condition);
	fprintf(sc, "set xrange [%g:%g]\nset offsets 0, 0, graph 0.08, graph 0.08\n", a->from_s,
		a->from_s + (double)nf / rec.rate_hz);
	/* the period marks run on y2 = [0:1], the full height */
	fprintf(sc, "set y2range [0:1]\nunset y2tics\n");
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#444444' lw 0.6 title 'signal'",
		gw_gp_file(g, "signal.dat"));
	for (int k = 0; k < 3; k++) {
		char name[32];

		if (!(faults & fl[k].bit))
			continue;
		snprintf(name, sizeof name, "period_%s.dat", fl[k].name);
		fprintf(sc, ", \\\n  %s using 1:(0):(0):(1) axes x1y2 with vectors nohead dt 2 "
			    "lc rgb '%s' title '%s'", gw_gp_file(g, name), fl[k].colour, fl[k].label);
	}
	fprintf(sc, "\n");
	st = finish(g);
	g = NULL;
out:
	free(buf);
	gw_gp_end(g);
	gw_filerun_close(&rec);
	return st;
}

/* ---- tsa -------------------------------------------------------------------------------- */

static int plot_tsa(const struct plot_args *a)
{
	struct gw_filerun rec;
	struct gw_kinematics kin;
	struct gw_tacho_opts to;
	struct gw_cot_opts co = { 0 };
	struct gw_tacho *t = NULL;
	struct gw_cot *cot = NULL;
	struct gw_gp *g = NULL;
	float *buf = NULL, *x = NULL, y[256];
	double *avg = NULL, *planets = NULL, *work = NULL;
	char tbuf[512], q[600];
	FILE *f, *sc;
	int st = gw_filerun_open(a->input, a->config, &rec), idx;

	if (st)
		return st;
	st = 2;
	idx = gw_filerun_sensor(&rec, a->sensor, WHO);
	if (idx < 0)
		goto out;
	st = 1;
	const struct gw_sensor_cfg *sens = &rec.cfg.sensor[idx];
	const struct gw_gearbox *gb = &rec.cfg.gearbox;
	const int spr = 1024;   /* 1024 per carrier rev: mesh harmonics 1..3 (65..195) and sidebands */
	const double n_rev_cap = a->revs > 0 ? a->revs : 1e9;

	if (!rec.cfg.has_tacho) {
		fprintf(stderr, WHO ": %s: no tacho channel in %s or the sidecar\n", rec.path,
			rec.cfg.path);
		goto out;
	}
	gw_kin_compute(gb, 1, &kin);
	gw_tacho_opts_default(&to);
	to.rate_hz = rec.rate_hz;
	to.threshold_v = rec.cfg.tacho.threshold_v;
	to.hysteresis_v = rec.cfg.tacho.hysteresis_v;
	to.pulses_per_rev = rec.cfg.tacho.pulses_per_rev;
	/* the carrier is the averaged shaft: carrier revolutions per tacho-shaft revolution */
	to.ratio = rec.cfg.tacho.shaft == GW_SHAFT_CARRIER ? 1 : fabs(kin.orders_input.carrier);
	co.rate_hz = rec.rate_hz;
	co.n_channels = 1;
	co.samples_per_rev = spr;
	co.max_order = 0.4 * spr;
	co.history_s = 30; /* the carrier turns slowly: 3 Hz at 890 rpm */
	size_t cap_revs = (size_t)fmin(n_rev_cap, (double)rec.frames / rec.rate_hz * 100 + 2);
	size_t n_x = 0;

	if (gw_tacho_new(&to, &t) < 0 || gw_cot_new(&co, &cot) < 0) {
		fprintf(stderr, WHO ": %s: cannot track the carrier at %g Hz\n", rec.path, rec.rate_hz);
		goto out;
	}
	buf = malloc(sizeof *buf * 4096 * (size_t)rec.channels);
	x = malloc(sizeof *x * (cap_revs + 1) * spr);
	if (!buf || !x)
		goto out;
	uint64_t epoch = gw_cot_epoch(cot);

	for (;;) {
		int64_t n = gw_filerun_read(&rec, buf, 4096);
		const int map = sens->channel;

		if (n <= 0)
			break;
		gw_tacho_push(t, buf + rec.cfg.tacho.channel, (size_t)n, (size_t)rec.channels);
		gw_cot_push(cot, buf, (size_t)n, (size_t)rec.channels, &map);
		size_t got;

		while ((got = gw_cot_run(cot, t, y, NULL, sizeof y / sizeof y[0])) > 0) {
			if (gw_cot_epoch(cot) != epoch) {
				/* a restart of the tracking: keep the longest clean stretch only */
				epoch = gw_cot_epoch(cot);
				n_x = 0;
			}
			for (size_t i = 0; i < got && n_x < cap_revs * spr; i++)
				x[n_x++] = y[i] * (float)(G_MS2 / (sens->sensitivity_mv_per_g * 1e-3));
		}
		if (n_x >= cap_revs * spr)
			break;
	}
	const size_t n_revs = n_x / spr;
	const int np = gb->n_planets;

	if (n_revs < 2) {
		fprintf(stderr, WHO ": %s: %zu carrier revolutions tracked; the average needs 2 or "
			"more\n", rec.path, n_revs);
		goto out;
	}
	const size_t spr_out = 512;  /* per planet (and sun) revolution: 21 per planet tooth */
	/* the carrier angle of sample 0: the tracking starts at 0 at the first tacho pulse. A
	 * carrier tacho pulses at the reference mark (0); an input tacho pulses once per input
	 * turn, so when all shafts start at the reference mark at time 0 (the simulator's
	 * convention; a rig needs a carrier tacho for this) the k-th input pulse is at carrier
	 * angle k Zs / (Zs + Zr), k = round(pulse time x input speed) */
	double carrier0_rev = 0;

	if (rec.cfg.tacho.shaft == GW_SHAFT_INPUT) {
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
		fprintf(stderr, WHO ": %s: the planet separation refuses %d planets of %d teeth\n",
			rec.path, np, gb->zp);
		goto out;
	}
	if (open_plot(a, &g))
		goto out;
	f = data_file(g, "tsa.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s: carrier angle_deg, carrier TSA m/s^2 (%zu carrier revolutions)\n",
		rec.path, sens->name, n_revs);
	for (int i = 0; i < spr; i++)
		fprintf(f, "%.4f %.5e\n", 360.0 * i / spr, avg[i]);
	fclose(f);
	f = data_file(g, "planets.dat");
	if (!f)
		goto out;
	fprintf(f, "# %s %s: McFadden planet separation (gw_tsa_planets): own angle_deg (of the "
		   "planet, of the sun), planet 1..%d averages m/s^2, sun average m/s^2\n",
		rec.path, sens->name, np);
	for (size_t i = 0; i < spr_out; i++) {
		fprintf(f, "%.4f", 360.0 * (double)i / (double)spr_out);
		for (int p = 0; p <= np; p++)
			fprintf(f, " %.5e", planets[(size_t)p * spr_out + i]);
		fputc('\n', f);
	}
	fclose(f);
	sc = gw_gp_script(g);
	fprintf(sc, "set multiplot layout %d,1 title %s font ',10'\n", np + 2,
		gw_gp_quote(title_of(a, tbuf, sizeof tbuf), q, sizeof q));
	fprintf(sc, "set xrange [0:360]\nset xtics 45 format '%%g°'\nunset xlabel\n"
		    "set lmargin 10\nset tmargin 1\nset bmargin 1.5\nset key top right font ',8'\n"
		    "set ylabel 'm/s²' font ',8'\nset ytics font ',7'\n");
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#444444' title 'carrier TSA, %s, %zu "
		    "carrier revs (x: carrier angle)'\n", gw_gp_file(g, "tsa.dat"), sens->name, n_revs);
	for (int p = 0; p <= np; p++) {
		char label[64];

		if (p < np)
			snprintf(label, sizeof label, "planet %d (x: planet angle, %d teeth)", p + 1, gb->zp);
		else
			snprintf(label, sizeof label, "sun (x: sun angle, %d teeth)", gb->zs);
		fprintf(sc, "plot %s using 1:%d with lines lc rgb '%s' title '%s'\n",
			gw_gp_file(g, "planets.dat"), 2 + p,
			p == np ? "#2ca02c" : p == 0 ? "#d62728" : "#1f77b4", label);
	}
	fprintf(sc, "unset multiplot\n");
	st = finish(g);
	g = NULL;
out:
	free(avg);
	free(planets);
	free(work);
	free(buf);
	free(x);
	gw_cot_free(cot);
	gw_tacho_free(t);
	gw_gp_end(g);
	gw_filerun_close(&rec);
	return st;
}

/* ---- tvms ------------------------------------------------------------------------------- */

#define TVMS_MAX_COLS 32

/* The CSV of `gearwatch simulate --tvms`: a header row of column names, the first the time,
 * the others one mesh stiffness each (N/m); the test stage's columns ("test_...") are drawn
 * when there are any, since the defects are there. The model's stiffness takes a few discrete
 * values (model/tvms.h): the two a column takes most often are the healthy single- and
 * double-contact levels, anything else is a defect drop. Only [--from, --from + --duration]
 * is read. */
static int cmp_double(const void *a, const void *b)
{
	const double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

static int plot_tvms(const struct plot_args *a)
{
	FILE *in = fopen(a->input, "r"), *f, *sc;
	char line[4096], *names[TVMS_MAX_COLS] = { 0 }, tbuf[512], q[600];
	int ncol = 0, use[TVMS_MAX_COLS] = { 0 }, st = 1, n_use = 0, n_test = 0;
	double *v = NULL, *sorted = NULL;
	size_t rows = 0, cap = 0;
	long lineno = 1;
	struct gw_gp *g = NULL;

	if (!in) {
		fprintf(stderr, WHO ": %s: %s\n", a->input, strerror(errno));
		return 1;
	}
	if (!fgets(line, sizeof line, in)) {
		fprintf(stderr, WHO ": %s:1: empty; expected a header row of column names\n", a->input);
		goto out;
	}
	line[strcspn(line, "\r\n")] = '\0';
	for (char *save = NULL, *t = strtok_r(line, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
		if (ncol == TVMS_MAX_COLS) {
			fprintf(stderr, WHO ": %s:1: more than %d columns\n", a->input, TVMS_MAX_COLS);
			goto out;
		}
		names[ncol] = strdup(t);
		if (!names[ncol])
			goto out;
		if (ncol > 0 && strncmp(t, "test_", 5) == 0)
			n_test++;
		ncol++;
	}
	for (int c = 1; c < ncol; c++)
		if (!n_test || strncmp(names[c], "test_", 5) == 0) {
			use[c] = 1;
			n_use++;
		}
	if (ncol < 2) {
		fprintf(stderr, WHO ": %s:1: expected a header 'time_s,MESH1,MESH2,...'\n", a->input);
		goto out;
	}
	while (fgets(line, sizeof line, in)) {
		char *p = line, *end;
		double t;

		lineno++;
		t = strtod(p, &end);
		if (end == p) {
			fprintf(stderr, WHO ": %s:%ld: expected %d comma-separated numbers\n", a->input,
				lineno, ncol);
			goto out;
		}
		if (t < a->from_s)
			continue;
		if (t > a->from_s + a->duration_s)
			break;
		if (rows == cap) {
			double *nv;

			cap = cap ? 2 * cap : 4096;
			nv = realloc(v, sizeof *v * cap * (size_t)ncol);
			if (!nv)
				goto out;
			v = nv;
		}
		for (int c = 0; c < ncol; c++) {
			v[rows * (size_t)ncol + (size_t)c] = strtod(p, &end);
			if (end == p || (c + 1 < ncol && *end != ',')) {
				fprintf(stderr, WHO ": %s:%ld: expected %d comma-separated numbers\n",
					a->input, lineno, ncol);
				goto out;
			}
			p = end + 1;
		}
		rows++;
	}
	if (rows < 2) {
		fprintf(stderr, WHO ": %s: %zu rows within %g..%g s; expected a stiffness series\n",
			a->input, rows, a->from_s, a->from_s + a->duration_s);
		goto out;
	}
	sorted = malloc(sizeof *sorted * rows);
	if (!sorted || open_plot(a, &g))
		goto out;
	f = data_file(g, "tvms.dat");
	if (!f)
		goto out;
	double lvl[TVMS_MAX_COLS][2] = { { 0 } };
	size_t drops[TVMS_MAX_COLS] = { 0 };

	for (int c = 1; c < ncol; c++) {
		size_t best_n[2] = { 0, 0 };

		if (!use[c])
			continue;
		for (size_t r = 0; r < rows; r++)
			sorted[r] = v[r * (size_t)ncol + (size_t)c];
		qsort(sorted, rows, sizeof *sorted, cmp_double);
		for (size_t i = 0; i < rows;) {
			size_t j = i;

			while (j < rows && fabs(sorted[j] - sorted[i]) <= 1e-6 * fabs(sorted[i]))
				j++;
			if (j - i > best_n[0]) {
				best_n[1] = best_n[0];
				lvl[c][1] = lvl[c][0];
				best_n[0] = j - i;
				lvl[c][0] = sorted[i];
			} else if (j - i > best_n[1]) {
				best_n[1] = j - i;
				lvl[c][1] = sorted[i];
			}
			i = j;
		}
		if (!best_n[1])
			lvl[c][1] = lvl[c][0];
	}
	fprintf(f, "# %s: %s, then per mesh: stiffness N/m, 1 where it is a defect drop (else NaN)\n#",
		a->input, names[0]);
	for (int c = 1; c < ncol; c++)
		if (use[c])
			fprintf(f, " %s drop", names[c]);
	fputc('\n', f);
	for (size_t r = 0; r < rows; r++) {
		fprintf(f, "%.7g", v[r * (size_t)ncol]);
		for (int c = 1; c < ncol; c++) {
			const double k = v[r * (size_t)ncol + (size_t)c];
			const bool drop = fabs(k - lvl[c][0]) > 1e-6 * fabs(lvl[c][0]) &&
					  fabs(k - lvl[c][1]) > 1e-6 * fabs(lvl[c][1]);

			if (!use[c])
				continue;
			drops[c] += drop;
			fprintf(f, " %.7g %s", k, drop ? "1" : "NaN");
		}
		fputc('\n', f);
	}
	fclose(f);
	sc = gw_gp_script(g);
	fprintf(sc, "set multiplot layout %d,1 title %s font ',10'\nset lmargin 12\nunset key\n",
		n_use, gw_gp_quote(title_of(a, tbuf, sizeof tbuf), q, sizeof q));
	fprintf(sc, "set style textbox opaque noborder\n");
	fprintf(sc, "set format x ''\nset format y '%%.1e'\nset ytics font ',7'\n"
		    "set tmargin 0.6\nset bmargin 0.6\nset offsets 0, 0, graph 0.1, graph 0.1\n");
	for (int c = 1, k = 0, col = 2; c < ncol; c++) {
		if (!use[c])
			continue;
		k++;
		if (k == n_use)
			fprintf(sc, "set format x '%%g'\nset xlabel %s\nset bmargin 3\n",
				gw_gp_quote(names[0], q, sizeof q));
		char shortname[64];
		const char *nm = names[c] + (strncmp(names[c], "test_", 5) == 0 ? 5 : 0);
		size_t nl = strlen(nm);

		/* "test_sun_p1_n_per_m" -> "sun p1 (N/m)" */
		if (nl > 8 && strcmp(nm + nl - 8, "_n_per_m") == 0)
			nl -= 8;
		snprintf(shortname, sizeof shortname, "%.*s (N/m)", (int)(nl < 40 ? nl : 40), nm);
		for (char *u = shortname; *u; u++)
			if (*u == '_')
				*u = ' ';
		fprintf(sc, "set ylabel %s font ',8'\n", gw_gp_quote(shortname, q, sizeof q));
		fprintf(sc, "set label 1 '%zu samples off the healthy levels %.3g / %.3g N/m' at graph "
			    "0.99, graph 0.88 right front boxed font ',7' tc rgb '%s'\n", drops[c],
			lvl[c][1] < lvl[c][0] ? lvl[c][1] : lvl[c][0],
			lvl[c][1] < lvl[c][0] ? lvl[c][0] : lvl[c][1],
			drops[c] ? "#d62728" : "#555555");
		fprintf(sc, "plot %s using 1:%d with steps lc rgb '#444444', '' using 1:($%d*$%d) "
			    "with points pt 7 ps 0.3 lc rgb '#d62728'\n",
			gw_gp_file(g, "tvms.dat"), col, col, col + 1);
		col += 2;
	}
	fprintf(sc, "unset multiplot\n");
	st = finish(g);
	g = NULL;
out:
	gw_gp_end(g);
	for (int c = 0; c < ncol; c++)
		free(names[c]);
	free(v);
	free(sorted);
	fclose(in);
	return st;
}

/* ---- trend ------------------------------------------------------------------------------ */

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

static int plot_trend(const struct plot_args *a)
{
	FILE *in = fopen(a->input, "r"), *sf = NULL, *df[MAX_TREND] = { 0 }, *sc;
	const char *feat[MAX_TREND];
	char *owned[MAX_TREND] = { 0 }, tbuf[512], q[600], line[1 << 16];
	double alert[MAX_TREND], danger[MAX_TREND], t0 = NAN, t_last = 0, seg_from = 0;
	int nf = a->n_features, st = 1, last_level = -1;
	bool rules_values = true;
	size_t n_points[MAX_TREND] = { 0 }, n_msgs = 0, n_state = 0;
	long lineno = 0;
	struct gw_gp *g = NULL;

	if (!in) {
		fprintf(stderr, WHO ": %s: %s\n", a->input, strerror(errno));
		return 1;
	}
	for (int i = 0; i < nf; i++)
		feat[i] = a->feature[i];
	for (int i = 0; i < MAX_TREND; i++)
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
				if (fn && !dup && nf < MAX_TREND) {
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
				if (!dup && nf < MAX_TREND) {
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
		fprintf(stderr, WHO ": %s: no alarm rules and no sb_*_db features in any line; name "
			"one with --feature\n", a->input);
		goto out;
	}
	if (open_plot(a, &g))
		goto out;
	sf = data_file(g, "state.dat");
	if (!sf)
		goto out;
	fprintf(sf, "# alarm state segments: from_s to_s (from the first message) state (0 ok, "
		    "1 alert, 2 danger)\n");
	for (int i = 0; i < nf; i++) {
		char name[32];

		snprintf(name, sizeof name, "trend_%d.dat", i);
		df[i] = data_file(g, name);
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
			fprintf(stderr, WHO ": %s:%ld: not a JSON line: %s\n", a->input, lineno, je.text);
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
		fprintf(stderr, WHO ": %s: no line with a time (wall_time_ms, wall_time%s)\n", a->input,
			a->stream_time ? " or stream_time_s" : "");
		goto out;
	}
	sc = gw_gp_script(g);
	fprintf(sc, "set multiplot title %s font ',10'\n",
		gw_gp_quote(title_of(a, tbuf, sizeof tbuf), q, sizeof q));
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
			drawn++ ? ", \\\n  " : "", gw_gp_file(g, name),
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
			gw_gp_file(g, "state.dat"));
	else
		fprintf(sc, "set label 5 'no state in the input' at graph 0.4, graph 0.5\n"
			    "plot NaN notitle\n");
	fprintf(sc, "unset multiplot\n");
	st = finish(g);
	g = NULL;
out:
	if (sf)
		fclose(sf);
	for (int i = 0; i < MAX_TREND; i++) {
		if (df[i])
			fclose(df[i]);
		free(owned[i]);
	}
	gw_gp_end(g);
	fclose(in);
	return st;
}

/* ---- command ---------------------------------------------------------------------------- */

static const struct {
	const char *name;
	int (*run)(const struct plot_args *a);
} kinds[] = {
	{ "spectrum", plot_spectrum }, { "ordermap", plot_ordermap }, { "tvms", plot_tvms },
	{ "signal", plot_signal },     { "tsa", plot_tsa },           { "trend", plot_trend },
};

__attribute__((format(printf, 1, 2))) static int usage_error(const char *fmt, ...)
{
	va_list ap;

	fprintf(stderr, WHO ": ");
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fprintf(stderr, "\n(see gearwatch plot --help)\n");
	return 2;
}

int gw_cmd_plot(int argc, char **argv)
{
	enum { O_ORDERS = 256, O_FREQ, O_LINEAR, O_FROM, O_DURATION, O_FAULT, O_REVS, O_STREAM, O_MAP_REVS };
	static const struct option options[] = {
		{ "output", required_argument, NULL, 'o' },
		{ "config", required_argument, NULL, 'c' },
		{ "size", required_argument, NULL, 's' },
		{ "data", required_argument, NULL, 'd' },
		{ "sensor", required_argument, NULL, 'S' },
		{ "orders", required_argument, NULL, O_ORDERS },
		{ "frequency", no_argument, NULL, O_FREQ },
		{ "linear", no_argument, NULL, O_LINEAR },
		{ "from", required_argument, NULL, O_FROM },
		{ "duration", required_argument, NULL, O_DURATION },
		{ "fault", required_argument, NULL, O_FAULT },
		{ "revs", required_argument, NULL, O_REVS },
		{ "stream-time", no_argument, NULL, O_STREAM },
		{ "map-revs", required_argument, NULL, O_MAP_REVS },
		{ "feature", required_argument, NULL, 'f' },
		{ "title", required_argument, NULL, 't' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	struct plot_args a = { .width = 1000, .height = 600, .duration_s = 0.5, .map_revs = 1 };
	int opt;

	optind = 1;
	while ((opt = getopt_long(argc, argv, "o:c:s:d:S:f:t:h", options, NULL)) != -1) {
		switch (opt) {
		case 'o':
			a.output = optarg;
			break;
		case 'c':
			a.config = optarg;
			break;
		case 's':
			if (gw_gp_parse_size(optarg, &a.width, &a.height) < 0)
				return usage_error("--size expects WxH in pixels (16..10000 each), got '%s'",
						   optarg);
			break;
		case 'd':
			a.data_dir = optarg;
			break;
		case 'S':
			a.sensor = optarg;
			break;
		case O_ORDERS:
			if (parse_range(optarg, &a.order_lo, &a.order_hi) < 0)
				return usage_error("--orders expects LO:HI with 0 <= LO < HI, got '%s'",
						   optarg);
			break;
		case O_FREQ:
			a.frequency = true;
			break;
		case O_LINEAR:
			a.linear = true;
			break;
		case O_FROM:
			if (gw_cli_parse_double(optarg, &a.from_s) < 0 || a.from_s < 0)
				return usage_error("--from expects seconds >= 0, got '%s'", optarg);
			break;
		case O_DURATION:
			if (gw_cli_parse_double(optarg, &a.duration_s) < 0 || a.duration_s <= 0 ||
			    a.duration_s > 60)
				return usage_error("--duration expects seconds (0 < S <= 60), got '%s'",
						   optarg);
			break;
		case O_FAULT:
			if (parse_faults(optarg, &a.faults) < 0)
				return usage_error("--fault expects sun, planet, ring or all, "
						   "comma-separated; got '%s'", optarg);
			a.faults_given = true;
			break;
		case O_REVS:
			if (gw_cli_parse_double(optarg, &a.revs) < 0 || a.revs < 2)
				return usage_error("--revs expects a number of carrier revolutions >= 2, "
						   "got '%s'", optarg);
			break;
		case O_MAP_REVS:
			if (gw_cli_parse_double(optarg, &a.map_revs) < 0 || a.map_revs < 0.25 ||
			    a.map_revs > 1000)
				return usage_error("--map-revs expects carrier revolutions per row "
						   "(0.25..1000), got '%s'", optarg);
			break;
		case O_STREAM:
			a.stream_time = true;
			break;
		case 'f':
			if (a.n_features == MAX_TREND)
				return usage_error("at most 8 --feature options (got '%s' too)", optarg);
			a.feature[a.n_features++] = optarg;
			break;
		case 't':
			a.title = optarg;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return 0;
		default:
			fputs(usage_text, stderr);
			return 2;
		}
	}
	if (argc - optind != 2) {
		fprintf(stderr, WHO ": expected KIND and INPUT\n%s", usage_text);
		return 2;
	}
	a.kind = argv[optind];
	a.input = argv[optind + 1];
	if (!a.output)
		return usage_error("-o OUT.png is required (plotting %s)", a.kind);
	for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
		if (strcmp(a.kind, kinds[i].name) == 0)
			return kinds[i].run(&a);
	return usage_error("unknown kind '%s'; valid: spectrum ordermap tvms signal tsa trend",
			   a.kind);
}
