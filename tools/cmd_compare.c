/* gearwatch compare: the seed's "compared and correlated" step. Both recordings go through
 * the same analysis (filerun.h), their averaged order spectra are compared in dB over the
 * analysed orders (Pearson correlation of 20 log10 amplitude, the simulated spectrum read at
 * the measured bins' orders) and so are the fault-family line levels (dB re the local mesh
 * line, every line of the sun, planet, ring and planet-pass families). Scale-free on
 * purpose: a model is rarely calibrated in absolute m/s^2, its pattern of lines should be. */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "filerun.h"
#include "plot_gp.h"

#define WHO "gearwatch compare"

static const char usage_text[] =
	"usage: gearwatch compare MEASURED SIMULATED [--config FILE] [-o OUT.png] [--json]\n\n"
	"Analyse two recordings (WAV + sidecar) with the same configuration and compare their\n"
	"averaged order spectra: the correlation coefficient of the two spectra in dB over the\n"
	"analysed orders, and of the fault-family line levels (sun, planet, ring, planet-pass\n"
	"sidebands, each in dB re its mesh line). Prints both; -o draws the two spectra side by\n"
	"side with the two scatter plots below.\n\n"
	"  -c, --config FILE    configuration (default: the installed gearwatch.conf, else\n"
	"                       etc/gearwatch.conf of the source tree)\n"
	"  -o, --output OUT.png the picture\n"
	"  -s, --size WxH       its size in pixels (default 1200x800)\n"
	"  -d, --data DIR       write and keep the data files and plot.gp in DIR\n"
	"  -S, --sensor NAME    accelerometer of both recordings (default: the first of each)\n"
	"      --orders LO:HI   reference orders compared (default 0.5 to the analysed maximum,\n"
	"                       [analysis] max_order: 200 carrier orders)\n"
	"  -j, --json           one JSON object instead of the text\n"
	"  -h, --help           this text\n\n"
	"Exit status 0, 1 when a recording cannot be analysed, 2 on usage errors.\n";

/* Pearson correlation of x and y; NAN for fewer than 3 points or a constant series. */
static double pearson(const double *x, const double *y, size_t n)
{
	double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;

	if (n < 3)
		return NAN;
	for (size_t i = 0; i < n; i++) {
		mx += x[i];
		my += y[i];
	}
	mx /= (double)n;
	my /= (double)n;
	for (size_t i = 0; i < n; i++) {
		sxx += (x[i] - mx) * (x[i] - mx);
		syy += (y[i] - my) * (y[i] - my);
		sxy += (x[i] - mx) * (y[i] - my);
	}
	return sxx > 0 && syy > 0 ? sxy / sqrt(sxx * syy) : NAN;
}

static double db_amp(double a)
{
	return 20 * log10(a > 1e-12 ? a : 1e-12);
}

/* Spectrum s read at order o (linear interpolation between bins). */
static double amp_at(const struct gw_filerun_spectrum *s, double o)
{
	const double x = o / s->order_step;
	const size_t i = (size_t)x;

	if (i + 1 >= s->n_bins)
		return s->amp[s->n_bins - 1];
	return s->amp[i] + (x - (double)i) * (s->amp[i + 1] - s->amp[i]);
}

static json_t *side_json(const struct gw_filerun *r, const struct gw_filerun_spectrum *s)
{
	json_t *fam = json_object();

	for (int f = 0; f < GW_FAMILY_COUNT; f++)
		json_object_set_new(fam, gw_family_name((enum gw_family)f),
				    json_real(s->fam[f].db_re_mesh));
	return json_pack("{s:s,s:s,s:I,s:f,s:f,s:o}", "path", r->path, "sensor", s->sensor,
			 "blocks", (json_int_t)s->blocks, "rpm", s->rpm_mean, "order_step",
			 s->order_step, "family_db_re_mesh", fam);
}

struct result {
	double lo, hi, r_spec, r_fam;
	size_t n_spec, n_fam;
	double *x, *ym, *ys;       /* spectrum points compared: order, measured dB, simulated dB */
	double *fm, *fs;           /* family line levels */
	int *ffam;
	double *forder;
};

static void result_free(struct result *c)
{
	free(c->x);
	free(c->ym);
	free(c->ys);
	free(c->fm);
	free(c->fs);
	free(c->ffam);
	free(c->forder);
}

static int correlate(const struct gw_filerun_spectrum *m, const struct gw_filerun_spectrum *s,
		     double lo, double hi, struct result *c)
{
	size_t nl = 0;

	c->lo = lo > 0 ? lo : 0.5;
	c->hi = hi > 0 ? hi : fmin(m->max_order, s->max_order);
	c->x = malloc(sizeof(double) * m->n_bins);
	c->ym = malloc(sizeof(double) * m->n_bins);
	c->ys = malloc(sizeof(double) * m->n_bins);
	for (int f = 0; f < GW_FAMILY_COUNT; f++)
		nl += m->fam[f].n_lines;
	c->fm = malloc(sizeof(double) * (nl + 1));
	c->fs = malloc(sizeof(double) * (nl + 1));
	c->ffam = malloc(sizeof(int) * (nl + 1));
	c->forder = malloc(sizeof(double) * (nl + 1));
	if (!c->x || !c->ym || !c->ys || !c->fm || !c->fs || !c->ffam || !c->forder)
		return -ENOMEM;
	for (size_t i = 1; i < m->n_bins; i++) {
		const double o = (double)i * m->order_step;

		if (o < c->lo || o > c->hi)
			continue;
		c->x[c->n_spec] = o;
		c->ym[c->n_spec] = db_amp(m->amp[i]);
		c->ys[c->n_spec] = db_amp(amp_at(s, o));
		c->n_spec++;
	}
	/* both come from the same gearbox and options, so the families list the same lines */
	for (int f = 0; f < GW_FAMILY_COUNT; f++)
		for (size_t i = 0; i < m->fam[f].n_lines && i < s->fam[f].n_lines; i++) {
			const struct gw_sideband_line *a = &m->fam[f].line[i], *b = &s->fam[f].line[i];

			if (a->db_re_mesh <= -299 || b->db_re_mesh <= -299)
				continue;
			c->fm[c->n_fam] = a->db_re_mesh;
			c->fs[c->n_fam] = b->db_re_mesh;
			c->ffam[c->n_fam] = f;
			c->forder[c->n_fam] = a->carrier_order;
			c->n_fam++;
		}
	c->r_spec = pearson(c->ym, c->ys, c->n_spec);
	c->r_fam = pearson(c->fm, c->fs, c->n_fam);
	return 0;
}

static int draw(const struct result *c, const struct gw_filerun *rm, const struct gw_filerun *rs,
		const struct gw_filerun_spectrum *m, const char *png, int w, int h, const char *data_dir)
{
	static const char *const colour[GW_FAMILY_COUNT] = { "#d62728", "#1f77b4", "#2ca02c",
							      "#9467bd" };
	char err[GW_ERR_MAX], q[4200];
	struct gw_gp *g = NULL;
	FILE *f, *sc;
	int st = GW_EXIT_FAILURE;

	if (gw_gp_begin(png, w, h, data_dir, &g, err) < 0)
		goto fail;
	f = gw_gp_data(g, "spectra.dat", err);
	if (!f)
		goto fail;
	fprintf(f, "# order measured_dB simulated_dB (re 1 m/s^2; %s vs %s)\n", rm->path, rs->path);
	for (size_t i = 0; i < c->n_spec; i++)
		fprintf(f, "%.5f %.3f %.3f\n", c->x[i], c->ym[i], c->ys[i]);
	fclose(f);
	f = gw_gp_data(g, "families.dat", err);
	if (!f)
		goto fail;
	fprintf(f, "# family_index carrier_order measured_dB_re_mesh simulated_dB_re_mesh family\n");
	for (size_t i = 0; i < c->n_fam; i++)
		fprintf(f, "%d %.4f %.2f %.2f %s\n", c->ffam[i], c->forder[i], c->fm[i], c->fs[i],
			gw_family_name((enum gw_family)c->ffam[i]));
	fclose(f);
	sc = gw_gp_script(g);
	fprintf(sc, "set multiplot layout 2,2 title 'measured vs simulated: spectrum r = %.3f, "
		    "fault families r = %.3f' font ',11'\n", c->r_spec, c->r_fam);
	fprintf(sc, "set xrange [%g:%g]\nset xlabel 'order (%s revolutions)'\n"
		    "set ylabel 'dB re 1 m/s²'\nunset key\n", c->lo, c->hi,
		m->ref == GW_SHAFT_CARRIER ? "carrier" : "input shaft");
	for (int m_h = 1; m_h <= m->n_mesh; m_h++) {
		const double x = m_h * rm->cfg.gearbox.zr * m->ref_per_carrier;

		if (x >= c->lo && x <= c->hi)
			fprintf(sc, "set arrow from %.5f, graph 0 to %.5f, graph 1 nohead dt 2 lc rgb "
				    "'#888888'\n", x, x);
	}
	fprintf(sc, "set title %s\n", gw_gp_quote(rm->path, q, sizeof q));
	fprintf(sc, "plot %s using 1:2 with lines lc rgb '#1f77b4' lw 0.7\n",
		gw_gp_file(g, "spectra.dat"));
	fprintf(sc, "set title %s\n", gw_gp_quote(rs->path, q, sizeof q));
	fprintf(sc, "plot %s using 1:3 with lines lc rgb '#d62728' lw 0.7\n",
		gw_gp_file(g, "spectra.dat"));
	fprintf(sc, "unset arrow\nset autoscale x\nset size ratio -1\n");
	fprintf(sc, "set title 'spectrum, %zu bins: r = %.3f'\nset xlabel 'measured (dB)'\n"
		    "set ylabel 'simulated (dB)'\n", c->n_spec, c->r_spec);
	fprintf(sc, "plot %s using 2:3 with dots lc rgb '#444444'\n", gw_gp_file(g, "spectra.dat"));
	fprintf(sc, "set title 'fault-family lines, %zu: r = %.3f'\nset key bottom right font ',8'\n"
		    "set xlabel 'measured (dB re mesh)'\nset ylabel 'simulated (dB re mesh)'\n",
		c->n_fam, c->r_fam);
	fprintf(sc, "plot ");
	for (int fam = 0; fam < GW_FAMILY_COUNT; fam++)
		fprintf(sc, "%s%s using ($1==%d?$3:NaN):4 with points pt 7 ps 0.6 lc rgb '%s' title '%s'",
			fam ? ", " : "", gw_gp_file(g, "families.dat"), fam, colour[fam],
			gw_family_name((enum gw_family)fam));
	fprintf(sc, ", x with lines dt 2 lc rgb '#888888' title 'equal'\nunset multiplot\n");
	if (gw_gp_run(g, err) < 0)
		goto fail;
	gw_gp_end(g);
	return GW_EXIT_OK;
fail:
	fprintf(stderr, WHO ": %s\n", err);
	gw_gp_end(g);
	return st;
}

struct compare_args {
	const char *config, *png, *data_dir, *sensor, *measured, *simulated;
	double lo, hi;
	int w, h;
	bool json;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct compare_args *a)
{
	enum { O_ORDERS = 256 };
	static const struct option options[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "output", required_argument, NULL, 'o' },
		{ "size", required_argument, NULL, 's' },
		{ "data", required_argument, NULL, 'd' },
		{ "sensor", required_argument, NULL, 'S' },
		{ "orders", required_argument, NULL, O_ORDERS },
		{ "json", no_argument, NULL, 'j' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int opt;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "c:o:s:d:S:jh", options)) != -1) {
		switch (opt) {
		case 'c':
			a->config = optarg;
			break;
		case 'o':
			a->png = optarg;
			break;
		case 's':
			if (gw_gp_parse_size(optarg, &a->w, &a->h) < 0)
				return gw_cli_usage_error("--size expects WxH in pixels (16..10000 "
							  "each), got '%s'", optarg);
			break;
		case 'd':
			a->data_dir = optarg;
			break;
		case 'S':
			a->sensor = optarg;
			break;
		case O_ORDERS:
			if (gw_cli_parse_range(optarg, &a->lo, &a->hi) < 0)
				return gw_cli_usage_error("--orders expects LO:HI with 0 <= LO < HI, "
							  "got '%s'", optarg);
			break;
		case 'j':
			a->json = true;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (argc - optind != 2)
		return gw_cli_usage_error("expected MEASURED and SIMULATED recordings");
	a->measured = argv[optind];
	a->simulated = argv[optind + 1];
	return -1;
}

static void print_result(const struct result *c, const struct gw_filerun *rm,
			 const struct gw_filerun *rs, const struct gw_filerun_spectrum *sm,
			 const struct gw_filerun_spectrum *ss, bool json)
{
	if (json) {
		json_t *o = json_object(), *fams = json_array();

		json_object_set_new(o, "measured", side_json(rm, sm));
		json_object_set_new(o, "simulated", side_json(rs, ss));
		json_object_set_new(o, "orders", json_pack("[f,f]", c->lo, c->hi));
		json_object_set_new(o, "spectrum_bins", json_integer((json_int_t)c->n_spec));
		json_object_set_new(o, "spectrum_correlation",
				    isfinite(c->r_spec) ? json_real(c->r_spec) : json_null());
		json_object_set_new(o, "family_lines", json_integer((json_int_t)c->n_fam));
		json_object_set_new(o, "family_correlation",
				    isfinite(c->r_fam) ? json_real(c->r_fam) : json_null());
		for (int f = 0; f < GW_FAMILY_COUNT; f++)
			json_array_append_new(fams, json_pack("{s:s,s:f,s:f}", "family",
				gw_family_name((enum gw_family)f), "measured_db_re_mesh",
				sm->fam[f].db_re_mesh, "simulated_db_re_mesh", ss->fam[f].db_re_mesh));
		json_object_set_new(o, "families", fams);
		json_dumpf(o, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
		putchar('\n');
		json_decref(o);
		return;
	}
	printf("measured:  %s  %s, %zu blocks, %.1f rpm\n", rm->path, sm->sensor, sm->blocks,
	       sm->rpm_mean);
	printf("simulated: %s  %s, %zu blocks, %.1f rpm\n", rs->path, ss->sensor, ss->blocks,
	       ss->rpm_mean);
	printf("spectrum correlation (dB, orders %.2f-%.2f, %zu bins): r = %.4f\n", c->lo, c->hi,
	       c->n_spec, c->r_spec);
	printf("fault-family correlation (%zu lines, dB re mesh): r = %.4f\n", c->n_fam, c->r_fam);
	printf("\n%-8s %12s %12s   family energy, dB re the mesh lines\n", "family",
	       "measured", "simulated");
	for (int f = 0; f < GW_FAMILY_COUNT; f++)
		printf("%-8s %12.2f %12.2f\n", gw_family_name((enum gw_family)f),
		       sm->fam[f].db_re_mesh, ss->fam[f].db_re_mesh);
}

static int run(const struct compare_args *a)
{
	struct gw_filerun *rm = calloc(1, sizeof *rm), *rs = calloc(1, sizeof *rs);
	struct gw_filerun_spectrum sm = { 0 }, ss = { 0 };
	struct result c = { 0 };
	int st = GW_EXIT_FAILURE;

	if (!rm || !rs || gw_cli_check_input(a->measured) || gw_cli_check_input(a->simulated))
		goto out;
	st = gw_filerun_open(a->measured, a->config, rm);
	if (st)
		goto out;
	st = gw_filerun_open(a->simulated, a->config, rs);
	if (st)
		goto out;
	st = gw_filerun_spectrum(rm, a->sensor, NULL, &sm);
	if (st)
		goto out;
	st = gw_filerun_spectrum(rs, a->sensor, NULL, &ss);
	if (st)
		goto out;
	st = GW_EXIT_FAILURE;
	if (sm.ref != ss.ref) {
		fprintf(stderr, WHO ": the recordings' order spectra have different reference shafts\n");
		goto out;
	}
	if (correlate(&sm, &ss, a->lo, a->hi, &c) < 0)
		goto out;
	if (c.n_spec < 3) {
		fprintf(stderr, WHO ": only %zu bins in orders %g..%g\n", c.n_spec, c.lo, c.hi);
		goto out;
	}
	print_result(&c, rm, rs, &sm, &ss, a->json);
	st = GW_EXIT_OK;
	if (a->png)
		st = draw(&c, rm, rs, &sm, a->png, a->w, a->h, a->data_dir);
out:
	result_free(&c);
	gw_filerun_spectrum_free(&sm);
	gw_filerun_spectrum_free(&ss);
	if (rm)
		gw_filerun_close(rm);
	if (rs)
		gw_filerun_close(rs);
	free(rm);
	free(rs);
	return st;
}

int gw_cmd_compare(int argc, char **argv)
{
	struct compare_args a = { .w = 1200, .h = 800 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
