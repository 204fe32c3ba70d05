/* gearwatch analyze: the offline run of the streaming analysis over a recording. */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "dsp/analysis.h"
#include "dsp/ospec.h"
#include "io/recording.h"

static const char usage_text[] =
	"usage: gearwatch analyze FILE [--config FILE] [--ref carrier|input] [--json]\n"
	"                         [--orders OUT.csv] [--map OUT.csv] [--speed tacho|vibration]\n\n"
	"Order-track a recording (any file libsndfile reads; float samples in volts, integer\n"
	"formats read as +/-1.0 at full scale times [source] full_scale_v) and print its speed range, strongest order lines, features\n"
	"and TSA metrics. The channel map comes from the sidecar JSON beside FILE (FILE with\n"
	"its extension replaced by .json, as `gearwatch simulate` writes it) when there is one,\n"
	"else from the configuration. Blocks, orders and sidebands follow its [analysis] section.\n\n"
	"  -c, --config FILE   configuration (default: the installed gearwatch.conf, else\n"
	"                      etc/gearwatch.conf of the source tree)\n"
	"  -r, --ref SHAFT     order reference: carrier (default from [analysis]) or input\n"
	"  -j, --json          one JSON object instead of the text report\n"
	"  -o, --orders FILE   averaged order spectrum of the first accelerometer as CSV\n"
	"                      'order,amplitude' (reference orders, m/s^2 peak)\n"
	"  -m, --map FILE      order map of the first accelerometer as CSV 'rpm,order,amplitude'\n"
	"                      (frames of 4 carrier revolutions, input rpm, m/s^2 peak)\n"
	"  -s, --speed SOURCE  tacho (default: the tacho, the vibration when it is dead) or\n"
	"                      vibration: the tacho only seeds the vibration tracker, the order\n"
	"                      tracking follows the mesh lines of the first accelerometer\n"
	"                      (to measure the tacholess fallback against the tacho)\n"
	"  -h, --help          this text\n";

#define READ_FRAMES 8192
#define TOP_LINES 10

struct run {
	const char *prog;
	double max_order;
	size_t blocks;
	double rpm_min, rpm_max, t_first, t_last;
	struct gw_tacho_stats tacho;
	uint64_t gaps, dropped;
	uint64_t bad_samples;   /* non-finite samples replaced by 0 */
	size_t n_accel;
	/* order spectrum average of the first accelerometer */
	double *power, *amp;
	struct gw_ospec_avg avg;
	size_t n_bins;
	double order_step;
	/* features: names from the first block, values summed */
	size_t n_feat;
	struct gw_feature *feat;
	double *sum;
	json_t *last_accel;     /* detail of the last block */
	json_t *block_list;
	FILE *map;
	int err;
};

static json_t *family_json(const struct gw_sideband_family *f)
{
	json_t *lines = json_array();

	for (size_t i = 0; i < f->n_lines; i++) {
		const struct gw_sideband_line *l = &f->line[i];

		json_array_append_new(lines, json_pack("{s:f,s:i,s:i,s:i,s:f,s:f,s:f,s:b,s:b}",
						       "carrier_order", l->carrier_order, "m", l->m,
						       "k", l->k, "j", l->j, "amplitude", l->amp,
						       "db_re_mesh", l->db_re_mesh, "db_re_tsa",
						       l->db_re_tsa, "shared", l->shared, "on_bin",
						       l->on_bin));
	}
	return json_pack("{s:f,s:f,s:f,s:f,s:o}", "energy", f->energy, "db_re_mesh", f->db_re_mesh,
			 "db_re_tsa", f->db_re_tsa, "exclusive_db_re_mesh", f->excl_db_re_mesh,
			 "lines", lines);
}

static double rms(const double *x, size_t n)
{
	double s = 0;

	for (size_t i = 0; i < n; i++)
		s += x[i] * x[i];
	return n ? sqrt(s / (double)n) : 0;
}

static json_t *accel_json(const struct gw_accel_result *a)
{
	json_t *o = json_object(), *lines = json_array(), *fam = json_object(), *env = json_array();
	json_t *mesh = json_array();

	json_object_set_new(o, "name", json_string(a->name));
	json_object_set_new(o, "channel", json_integer(a->channel));
	json_object_set_new(o, "time", json_pack("{s:f,s:f,s:f,s:f,s:f}", "rms", a->time.rms,
						 "peak", a->time.peak, "crest", a->time.crest,
						 "kurtosis", a->time.kurtosis, "mean", a->time.mean));
	json_object_set_new(o, "velocity_rms_mm_s", json_real(a->velocity_rms_mm_s));
	for (size_t i = 0; i < a->n_lines; i++)
		json_array_append_new(lines, json_pack("{s:f,s:f}", "order", a->line[i].order,
						       "amplitude", a->line[i].amp));
	json_object_set_new(o, "order_lines", lines);
	for (int m = 0; m < GW_MAX_MESH_HARMONICS; m++)
		json_array_append_new(mesh, json_real(a->mesh_amp[m]));
	json_object_set_new(o, "mesh_amplitude", mesh);
	mesh = json_array();
	for (int m = 0; m < GW_MAX_MESH_HARMONICS; m++)
		json_array_append_new(mesh, json_pack("{s:f,s:f}", "carrier_order",
						      a->mesh_ref_order[m], "amplitude",
						      a->mesh_ref_amp[m]));
	json_object_set_new(o, "mesh_reference", mesh);
	for (int f = 0; f < GW_FAMILY_COUNT; f++)
		json_object_set_new(fam, gw_family_name((enum gw_family)f), family_json(&a->family[f]));
	json_object_set_new(o, "sideband_families", fam);
	for (int i = 0; i < GW_ANALYSIS_ENV_LINES; i++)
		json_array_append_new(env, json_pack("{s:s,s:i,s:f,s:f}", "fault", a->env[i].what,
						     "harmonic", a->env[i].harmonic, "order",
						     a->env[i].order, "amplitude", a->env[i].amp));
	json_object_set_new(o, "envelope", env);
	if (a->has_tsa)
		json_object_set_new(o, "tsa", json_pack("{s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}",
							"fm0", a->gear.fm0, "fm4", a->gear.fm4, "na4",
							a->gear.na4, "m6a", a->gear.m6a, "m8a",
							a->gear.m8a, "er", a->gear.er, "ser",
							a->gear.ser, "si", a->gear.si, "tsa_rms",
							a->gear.tsa_rms, "regular_rms",
							a->gear.regular_rms, "residual_rms",
							a->gear.residual_rms, "difference_rms",
							a->gear.difference_rms));
	else
		json_object_set_new(o, "tsa", json_null());
	if (a->has_planets) {
		json_t *pl = json_array();

		for (int p = 0; p < a->n_planets; p++)
			json_array_append_new(pl, json_real(rms(a->planet_avg + (size_t)p * a->planet_len,
								a->planet_len)));
		json_object_set_new(o, "planet_separation",
				    json_pack("{s:o,s:f}", "planet_rms", pl, "sun_rms",
					      rms(a->sun_avg, a->sun_len)));
	}
	return o;
}

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct run *u = user;

	if (u->err)
		return;
	if (!u->blocks) {
		u->n_bins = r->accel[0].n_order_bins;
		u->order_step = r->order_step;
		u->power = malloc(u->n_bins * sizeof(double));
		u->amp = malloc(u->n_bins * sizeof(double));
		u->n_feat = r->n_features;
		u->feat = malloc(u->n_feat * sizeof *u->feat);
		u->sum = calloc(u->n_feat, sizeof(double));
		if (!u->power || !u->amp || !u->feat || !u->sum) {
			u->err = -ENOMEM;
			return;
		}
		memcpy(u->feat, r->features, u->n_feat * sizeof *u->feat);
		gw_ospec_avg_init(&u->avg, u->power, u->n_bins);
		u->rpm_min = r->rpm_min;
		u->rpm_max = r->rpm_max;
		u->t_first = r->t_start_s;
	}
	/* sweep blocks are shorter: the average is of the blocks at the first one's resolution */
	if (r->accel[0].n_order_bins == u->n_bins)
		gw_ospec_avg_add(&u->avg, r->accel[0].order_amp);
	for (size_t i = 0; i < u->n_feat && i < r->n_features; i++)
		u->sum[i] += r->features[i].value;
	if (r->rpm_min < u->rpm_min)
		u->rpm_min = r->rpm_min;
	if (r->rpm_max > u->rpm_max)
		u->rpm_max = r->rpm_max;
	u->t_last = r->t_end_s;
	u->tacho = r->tacho;
	u->gaps = r->gaps;
	u->dropped = r->dropped_blocks;
	u->n_accel = r->n_accel;
	json_decref(u->last_accel);
	u->last_accel = json_array();
	for (size_t i = 0; i < r->n_accel; i++)
		json_array_append_new(u->last_accel, accel_json(&r->accel[i]));
	json_array_append_new(u->block_list,
			      json_pack("{s:I,s:f,s:f,s:f,s:f,s:f,s:s}", "block", (json_int_t)r->block,
					"t_start_s", r->t_start_s, "t_end_s", r->t_end_s, "rpm_mean",
					r->rpm_mean, "rpm_min", r->rpm_min, "rpm_max", r->rpm_max,
					"speed_source", gw_speed_source_name(r->speed_source)));
	u->blocks++;
}

static void on_map(const struct gw_analysis_map_row *row, void *user)
{
	struct run *u = user;

	for (size_t i = 0; i < row->n_bins; i++) {
		double order = (double)i * row->order_step;

		if (order > u->max_order)
			break;
		fprintf(u->map, "%.3f,%.6g,%.6g\n", row->rpm, order, row->amp[i]);
	}
}

static bool is_tsa_feature(const char *name)
{
	static const char *const tsa[] = { ".fm0", ".fm4", ".na4", ".m6a", ".m8a", ".er", ".ser",
					   ".si", ".tsa_rms", ".residual_rms", ".difference_rms" };
	size_t n = strlen(name);

	for (size_t i = 0; i < sizeof tsa / sizeof tsa[0]; i++) {
		size_t m = strlen(tsa[i]);

		if (n > m && strcmp(name + n - m, tsa[i]) == 0)
			return true;
	}
	return false;
}

static int write_orders(struct run *u, const char *path)
{
	FILE *f = fopen(path, "w");

	if (!f) {
		fprintf(stderr, "%s: %s: %s\n", u->prog, path, strerror(errno));
		return GW_EXIT_FAILURE;
	}
	fprintf(f, "order,amplitude\n");
	for (size_t i = 0; i < u->n_bins; i++) {
		double order = (double)i * u->order_step;

		if (order > u->max_order)
			break;
		fprintf(f, "%.6g,%.6g\n", order, u->amp[i]);
	}
	if (fclose(f) != 0) {
		fprintf(stderr, "%s: %s: %s\n", u->prog, path, strerror(errno));
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

static int report(struct run *u, const char *file, const struct gw_recording_info *info,
		  const char *map_from,
		  const struct gw_config *cfg, enum gw_shaft ref, int spr, bool json)
{
	double orders[TOP_LINES], amps[TOP_LINES];
	/* bins above max_order lie in the anti-alias filter's transition band: not lines */
	size_t n_analysed = (size_t)(u->max_order / u->order_step) + 1;
	size_t nl = gw_ospec_top_lines(u->amp, n_analysed < u->n_bins ? n_analysed : u->n_bins,
				       1 / u->order_step, 0.5, TOP_LINES, orders, amps);
	const double dur = (double)info->frames / info->rate_hz;

	if (json) {
		json_t *root = json_object(), *lines = json_array(), *feats = json_object();

		json_object_set_new(root, "file", json_string(file));
		json_object_set_new(root, "rate_hz", json_integer(info->rate_hz));
		json_object_set_new(root, "channels", json_integer(info->channels));
		json_object_set_new(root, "duration_s", json_real(dur));
		json_object_set_new(root, "bad_samples", json_integer((json_int_t)u->bad_samples));
		json_object_set_new(root, "channel_map", json_string(map_from));
		json_object_set_new(root, "reference", json_string(gw_shaft_name(ref)));
		json_object_set_new(root, "samples_per_rev", json_integer(spr));
		json_object_set_new(root, "max_order", json_real(u->max_order));
		json_object_set_new(root, "block_carrier_revs",
				    json_real(cfg->analysis.block_carrier_revs));
		json_object_set_new(root, "blocks", json_integer((json_int_t)u->blocks));
		json_object_set_new(root, "rpm", json_pack("{s:f,s:f}", "min", u->rpm_min, "max",
							   u->rpm_max));
		json_object_set_new(root, "tacho", json_pack("{s:I,s:I,s:I,s:I}", "pulses",
							     (json_int_t)u->tacho.pulses, "missing",
							     (json_int_t)u->tacho.missing, "extra",
							     (json_int_t)u->tacho.extra, "resets",
							     (json_int_t)u->tacho.resets));
		json_object_set_new(root, "gaps", json_integer((json_int_t)u->gaps));
		json_object_set_new(root, "dropped_blocks", json_integer((json_int_t)u->dropped));
		for (size_t i = 0; i < nl; i++)
			json_array_append_new(lines, json_pack("{s:f,s:f}", "order", orders[i],
							       "amplitude", amps[i]));
		json_object_set_new(root, "order_lines", lines);
		for (size_t i = 0; i < u->n_feat; i++)
			json_object_set_new(feats, u->feat[i].name,
					    json_real(u->sum[i] / (double)u->blocks));
		json_object_set_new(root, "features", feats);
		json_object_set_new(root, "accelerometers", json_incref(u->last_accel));
		json_object_set_new(root, "block_list", json_incref(u->block_list));
		int r = json_dumpf(root, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(8));

		putchar('\n');
		json_decref(root);
		return r == 0 ? GW_EXIT_OK : GW_EXIT_FAILURE;
	}
	printf("file: %s (%d Hz, %d channels, %.2f s), channel map from %s\n", file,
	       info->rate_hz, info->channels, dur, map_from);
	if (u->bad_samples)
		printf("bad samples: %llu non-finite samples replaced by 0\n",
		       (unsigned long long)u->bad_samples);
	printf("speed: %.1f .. %.1f rpm (input shaft), %.2f .. %.2f s analysed\n", u->rpm_min,
	       u->rpm_max, u->t_first, u->t_last);
	printf("tacho: %llu pulses, %llu missing, %llu extra, %llu resets; %llu gaps, %llu "
	       "dropped blocks\n",
	       (unsigned long long)u->tacho.pulses, (unsigned long long)u->tacho.missing,
	       (unsigned long long)u->tacho.extra, (unsigned long long)u->tacho.resets,
	       (unsigned long long)u->gaps, (unsigned long long)u->dropped);
	printf("analysis: %zu block(s) of %g carrier revolutions, reference %s, %d samples/rev, "
	       "orders up to %g\n\n",
	       u->blocks, cfg->analysis.block_carrier_revs, gw_shaft_name(ref), spr, u->max_order);
	printf("strongest order lines (%s, %s orders, averaged):\n", cfg->sensor[0].name,
	       gw_shaft_name(ref));
	for (size_t i = 0; i < nl; i++)
		printf("  %10.4f  %10.5f m/s^2\n", orders[i], amps[i]);
	printf("\nfeatures (mean over blocks):\n");
	for (size_t i = 0; i < u->n_feat; i++)
		if (!is_tsa_feature(u->feat[i].name))
			printf("  %-28s %12.5g %s\n", u->feat[i].name, u->sum[i] / (double)u->blocks,
			       u->feat[i].unit);
	printf("\nTSA metrics (carrier, mean over blocks):\n");
	for (size_t i = 0; i < u->n_feat; i++)
		if (is_tsa_feature(u->feat[i].name))
			printf("  %-28s %12.5g %s\n", u->feat[i].name, u->sum[i] / (double)u->blocks,
			       u->feat[i].unit);
	return GW_EXIT_OK;
}

struct analyze_args {
	const char *config, *orders_path, *map_path, *ref_arg, *file;
	bool json, vibration;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct analyze_args *a)
{
	static const struct option options[] = {
		{ "config", required_argument, NULL, 'c' }, { "ref", required_argument, NULL, 'r' },
		{ "json", no_argument, NULL, 'j' },         { "orders", required_argument, NULL, 'o' },
		{ "map", required_argument, NULL, 'm' },    { "help", no_argument, NULL, 'h' },
		{ "speed", required_argument, NULL, 's' },  { NULL, 0, NULL, 0 },
	};
	int opt;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "c:r:jo:m:s:h", options)) != -1) {
		switch (opt) {
		case 'c':
			a->config = optarg;
			break;
		case 'r':
			if (strcmp(optarg, "carrier") != 0 && strcmp(optarg, "input") != 0)
				return gw_cli_usage_error("--ref expects carrier or input, got '%s'",
							  optarg);
			a->ref_arg = optarg;
			break;
		case 'j':
			a->json = true;
			break;
		case 'o':
			a->orders_path = optarg;
			break;
		case 'm':
			a->map_path = optarg;
			break;
		case 's':
			if (strcmp(optarg, "tacho") != 0 && strcmp(optarg, "vibration") != 0)
				return gw_cli_usage_error("--speed expects tacho or vibration, got '%s'",
							  optarg);
			a->vibration = strcmp(optarg, "vibration") == 0;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind >= argc)
		return gw_cli_usage_error("a recording FILE is required");
	if (optind + 1 < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind + 1]);
	a->file = argv[optind];
	return -1;
}

/* Push the whole recording through the analysis. 0, or 1 with the message printed. */
static int read_all(struct run *u, struct gw_recording *rec, const struct gw_recording_info *info,
		    struct gw_analysis *a)
{
	float *buf = malloc(READ_FRAMES * (size_t)info->channels * sizeof(float));
	char err[GW_ERR_MAX];
	int64_t got;
	int status = GW_EXIT_FAILURE;

	if (!buf)
		goto out;
	while ((got = gw_recording_read(rec, buf, READ_FRAMES, &u->bad_samples, err)) > 0)
		gw_analysis_push(a, buf, (size_t)got, (size_t)info->channels);
	if (got < 0) {
		fprintf(stderr, "%s: %s\n", u->prog, err);
		goto out;
	}
	gw_analysis_flush(a);
	if (u->err) {
		fprintf(stderr, "%s: out of memory\n", u->prog);
		goto out;
	}
	status = GW_EXIT_OK;
out:
	free(buf);
	return status;
}

static int run(const struct analyze_args *args)
{
	const char *prog = "gearwatch analyze", *file = args->file, *map_path = args->map_path;
	struct gw_config cfg;
	int status = GW_EXIT_FAILURE, r = gw_cli_load_config(args->config, &cfg);

	if (r)
		return r;

	const struct gw_recording_info *info;
	struct gw_recording *rec = NULL;
	struct gw_analysis *a = NULL;
	struct run u = { .prog = prog };
	char err[GW_ERR_MAX];
	const char *map_from;

	if (gw_cli_check_input(file))
		goto out;
	if (gw_recording_open(file, cfg.source.full_scale_v, &rec, err) < 0 ||
	    gw_config_map_recording(&cfg, rec, GW_MAP_AUTO, err) < 0 ||
	    gw_config_check_recording(&cfg, rec, err) < 0) {
		fprintf(stderr, "%s: %s\n", prog, err);
		goto out;
	}
	info = gw_recording_info(rec);
	map_from = info->sidecar[0] ? info->sidecar : cfg.path;
	if (args->ref_arg)
		cfg.analysis.reference = strcmp(args->ref_arg, "input") == 0 ? GW_SHAFT_INPUT
									     : GW_SHAFT_CARRIER;

	struct gw_analysis_opts o;
	struct gw_kinematics k;

	gw_analysis_opts_default(&o, &cfg.analysis);
	o.sweep_bin_rpm = cfg.analysis.sweep_blocks ? cfg.diagnosis.bin_rpm : 0;
	o.on_result = on_result;
	o.user = &u;
	o.vibration_only = args->vibration;
	if (map_path) {
		if (gw_kin_compute(&cfg.gearbox, 1.0, &k) < 0)
			goto out;
		o.map_revs = o.ref == GW_SHAFT_CARRIER ? 4 : 4 / fabs(k.carrier_hz);
		o.on_map = on_map;
		u.map = fopen(map_path, "w");
		if (!u.map) {
			fprintf(stderr, "%s: %s: %s\n", prog, map_path, strerror(errno));
			goto out;
		}
		fprintf(u.map, "rpm,order,amplitude\n");
	}
	struct gw_rig rig = gw_config_rig(&cfg);
	r = gw_analysis_new(&rig, info->rate_hz, &o, &a);
	if (r < 0) {
		fprintf(stderr, "%s: cannot set up the analysis: %s (check [analysis] in %s: "
				"samples_per_rev a power of two above 2.2 max_order, max_order above "
				"the mesh order)\n",
			prog, strerror(-r), cfg.path);
		goto out;
	}
	u.max_order = gw_analysis_max_order(a);
	u.block_list = json_array();
	if (read_all(&u, rec, info, a))
		goto out;
	if (!u.blocks) {
		fprintf(stderr,
			"%s: %s: no complete analysis block: one needs %g carrier revolutions of "
			"tracked speed (the recording has %.2f s; at 890 rpm a block takes about "
			"%.1f s)\n",
			prog, file, cfg.analysis.block_carrier_revs,
			(double)info->frames / info->rate_hz,
			cfg.analysis.block_carrier_revs / (890 / 60.0 * 16 / 81));
		goto out;
	}
	gw_ospec_avg_get(&u.avg, u.amp);
	if (args->orders_path && write_orders(&u, args->orders_path))
		goto out;
	status = report(&u, file, info, map_from, &cfg, o.ref, gw_analysis_samples_per_rev(a),
			args->json);
out:
	if (u.map && fclose(u.map) != 0 && status == GW_EXIT_OK) {
		fprintf(stderr, "%s: %s: %s\n", prog, map_path, strerror(errno));
		status = GW_EXIT_FAILURE;
	}
	gw_analysis_free(a);
	gw_recording_close(rec);
	free(u.power);
	free(u.amp);
	free(u.feat);
	free(u.sum);
	json_decref(u.last_accel);
	json_decref(u.block_list);
	return status;
}

int gw_cmd_analyze(int argc, char **argv)
{
	struct analyze_args a = { 0 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
