/* gearwatch simulate: run the rig model and write a recording (float WAV + sidecar JSON)
 * and/or the mesh stiffness of every mesh as CSV. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/clock.h"
#include "cli.h"
#include "commands.h"
#include "io/sidecar.h"
#include "model.h"
#include "planar.h"
#include "profile.h"

static const char usage_text[] =
	"usage: gearwatch simulate --profile SPEC [--condition C] [--spall-severity X]\n"
	"                          [--crack-severity X] [--load NM] [--rate HZ] [--duration S]\n"
	"                          [--noise G] [--seed N] [--start TIME] [--config FILE]\n"
	"                          [--model M] [--spall-flank F] [--planar-params FILE]\n"
	"                          [-o OUT.wav] [--tvms OUT.csv]\n\n"
	"Simulate the configured two-stage planetary rig (lumped-mass model, docs/theory.md\n"
	"section 4) and write the accelerometer channels and the tacho as a\n"
	"float32 WAV, channels in the order of the configuration's channel numbers, with\n"
	"OUT.json beside it describing them; and/or the mesh stiffness of every mesh.\n\n"
	"  -p, --profile SPEC       input shaft speed: steady:RPM, ramp:RPM0:RPM1:SECONDS or\n"
	"                           csv:FILE (rows time_s,rpm) (required)\n"
	"  -C, --condition C        healthy (default), spall (planet 1), crack (sun) or combined\n"
	"      --spall-severity X   spall size, 1 = the seed's 20 x 3 x 2 mm (default 1, 0-10).\n"
	"                           torsional: scales the lost width only, and 1 already loses\n"
	"                           the whole 20 mm face over the spall (1-10 give the same).\n"
	"                           planar: scales length, extent and depth: 0.25 is a 5 x 0.75 x\n"
	"                           0.5 mm spall (a quarter of the face); 1 spans the face over\n"
	"                           3 mm of profile (0.54 mesh cycles); above 1 it keeps growing\n"
	"                           along the profile until it covers the whole contact (about 2.6)\n"
	"      --crack-severity X   crack depth, 1 = the seed's 5 mm at 70 deg (default 1, 0-10);\n"
	"                           torsional: held at the tooth's centreline from 0.83 (4.1 mm).\n"
	"                           planar: past the centreline (0.92) the crack goes on to the\n"
	"                           opposite flank: at 1.85 (9.25 mm) the tooth is cut through at\n"
	"                           the root and its pair carries nothing; deeper is the same\n"
	"  -m, --model M            planar (36 DOF, bearings and supports fitted to the rig's\n"
	"                           measured modes, sensors as accelerations; docs/theory.md 4)\n"
	"                           or torsional (12 DOF, hand-set structure filters); default:\n"
	"                           the configuration's [model] kind, planar\n"
	"      --spall-flank F      the spalled flank of planet 1's tooth: ring (R-P1), sun (S-P1)\n"
	"                           or both (default: planar ring, as the seed; torsional both)\n"
	"      --planar-params FILE the planar model's parameters (default: model-planar.conf\n"
	"                           beside the configuration, else the built-in fitted values)\n"
	"  -l, --load NM            torque on the test ring, N m (default [model] load_nm, 600)\n"
	"  -r, --rate HZ            sample rate, integer Hz, 1000-1000000 (default 51200)\n"
	"  -d, --duration S         seconds to simulate (default: the ramp or CSV length, else 10)\n"
	"  -n, --noise G            RMS white noise added to each accelerometer, g (default 0)\n"
	"  -s, --seed N             seed of the noise (default 1); same seed, same output\n"
	"      --start TIME         when the recording is to have begun, ISO 8601 such as\n"
	"                           2026-12-14T08:00:00Z (no zone: local time); the sidecar's\n"
	"                           start_time, from which a replay dates its history (default:\n"
	"                           now)\n"
	"  -c, --config FILE        configuration (default: the installed gearwatch.conf, else\n"
	"                           etc/gearwatch.conf of the source tree)\n"
	"  -o, --output OUT.wav     the recording; OUT.json is written beside it\n"
	"  -t, --tvms OUT.csv       the mesh stiffness (N/m) of every mesh at every sample:\n"
	"                           time_s, test S-P1..N, test R-P1..N, reaction S-P*, R-P*\n"
	"  -h, --help               this text\n"
	"At least one of -o and --tvms is required. A progress bar goes to stderr when it is a\n"
	"terminal.\n";

#define BLOCK_FRAMES 8192

struct simulate_args {
	const char *config, *profile, *out, *tvms, *planar;
	struct gw_sim_opts sim;
	bool spall_given, crack_given, model_given;
	double duration_s;
	int64_t start_ms;
};

static int bad(const char *what, const char *got)
{
	return gw_cli_usage_error("%s, got '%s'", what, got);
}

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct simulate_args *a)
{
	static const struct option options[] = {
		{ "profile", required_argument, NULL, 'p' },
		{ "condition", required_argument, NULL, 'C' },
		{ "spall-severity", required_argument, NULL, 'S' },
		{ "crack-severity", required_argument, NULL, 'K' },
		{ "load", required_argument, NULL, 'l' },
		{ "rate", required_argument, NULL, 'r' },
		{ "duration", required_argument, NULL, 'd' },
		{ "noise", required_argument, NULL, 'n' },
		{ "seed", required_argument, NULL, 's' },
		{ "start", required_argument, NULL, 'T' },
		{ "config", required_argument, NULL, 'c' },
		{ "output", required_argument, NULL, 'o' },
		{ "tvms", required_argument, NULL, 't' },
		{ "model", required_argument, NULL, 'm' },
		{ "spall-flank", required_argument, NULL, 'F' },
		{ "planar-params", required_argument, NULL, 'P' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	double v;
	int opt;

	gw_sim_opts_default(&a->sim);
	a->start_ms = (int64_t)llround(gw_wall_now() * 1000);
	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "p:C:l:r:d:n:s:c:o:t:m:h", options)) != -1) {
		switch (opt) {
		case 'p':
			a->profile = optarg;
			break;
		case 'C':
			if (gw_condition_parse(optarg, &a->sim.condition) < 0)
				return bad("--condition expects healthy, spall, crack or combined", optarg);
			break;
		case 'S':
		case 'K':
			if (gw_cli_parse_double(optarg, &v) < 0 || v < 0 || v > 10)
				return bad(opt == 'S' ? "--spall-severity expects a number in [0, 10]"
						      : "--crack-severity expects a number in [0, 10]",
					   optarg);
			if (opt == 'S') {
				a->sim.spall_severity = v;
				a->spall_given = true;
			} else {
				a->sim.crack_severity = v;
				a->crack_given = true;
			}
			break;
		case 'l':
			if (gw_cli_parse_double(optarg, &v) < 0 || fabs(v) > 1e6)
				return bad("--load expects a torque in N m, |NM| <= 1e6", optarg);
			a->sim.load_nm = v;
			break;
		case 'r':
			if (gw_cli_parse_double(optarg, &v) < 0 || v < 1000 || v > 1e6 || v != floor(v))
				return bad("--rate expects an integer rate in Hz, 1000-1000000", optarg);
			a->sim.rate_hz = v;
			break;
		case 'd':
			if (gw_cli_parse_double(optarg, &v) < 0 || !(v > 0) || v > 1e5)
				return bad("--duration expects seconds, 0 < S <= 1e5", optarg);
			a->duration_s = v;
			break;
		case 'n':
			if (gw_cli_parse_double(optarg, &v) < 0 || v < 0 || v > 1e3)
				return bad("--noise expects an RMS level in g, 0-1000", optarg);
			a->sim.noise_g = v;
			break;
		case 's': {
			char *end;

			errno = 0;
			const unsigned long long s = strtoull(optarg, &end, 10);

			if (end == optarg || *end || errno || optarg[0] == '-')
				return bad("--seed expects a non-negative integer", optarg);
			a->sim.seed = s;
			break;
		}
		case 'T':
			if (gw_parse_wall_time(optarg, &a->start_ms) < 0)
				return bad("--start expects an ISO 8601 time such as 2026-12-14T08:00:00Z",
					   optarg);
			break;
		case 'c':
			a->config = optarg;
			break;
		case 'o':
			a->out = optarg;
			break;
		case 't':
			a->tvms = optarg;
			break;
		case 'm':
			if (gw_model_kind_parse(optarg, &a->sim.model) < 0)
				return bad("--model expects torsional or planar", optarg);
			a->model_given = true;
			break;
		case 'F':
			if (strcmp(optarg, "ring") == 0)
				a->sim.spall_flank = GW_FLANK_RING;
			else if (strcmp(optarg, "sun") == 0)
				a->sim.spall_flank = GW_FLANK_SUN;
			else if (strcmp(optarg, "both") == 0)
				a->sim.spall_flank = GW_FLANK_BOTH;
			else
				return bad("--spall-flank expects ring, sun or both", optarg);
			break;
		case 'P':
			a->planar = optarg;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	if (!a->profile)
		return gw_cli_usage_error("--profile is required");
	if (!a->out && !a->tvms)
		return gw_cli_usage_error("nothing to write: give -o OUT.wav and/or --tvms OUT.csv");
	const enum gw_condition c = a->sim.condition;

	if (a->spall_given && c != GW_COND_SPALL && c != GW_COND_COMBINED)
		return gw_cli_usage_error("--spall-severity needs --condition spall or combined");
	if (a->crack_given && c != GW_COND_CRACK && c != GW_COND_COMBINED)
		return gw_cli_usage_error("--crack-severity needs --condition crack or combined");
	return -1;
}

/* Once the configuration has said which model runs (an exit status, or -1 to go on). */
static int check_model(const struct simulate_args *a)
{
	if (a->planar && a->sim.model != GW_MODEL_PLANAR)
		return gw_cli_usage_error("--planar-params needs the planar model (--model planar "
					  "or [model] kind = planar)");
	if (a->sim.spall_flank != GW_FLANK_DEFAULT && a->sim.model != GW_MODEL_PLANAR)
		return gw_cli_usage_error("--spall-flank needs the planar model (the torsional "
					  "model keeps both flanks)");
	return -1;
}

static void progress(double done, double total)
{
	static int last = -1;
	const int pct = total > 0 ? (int)(100.0 * done / total) : 100;

	if (pct == last)
		return;
	last = pct;
	fprintf(stderr, "\rsimulate [%-40.*s] %3d%%", pct * 40 / 100,
		"########################################", pct);
	if (pct >= 100)
		fputc('\n', stderr);
}

static int write_tvms(const char *path, const struct gw_model *m, int np, double rate,
		      uint64_t frames)
{
	FILE *f = fopen(path, "we");
	double k[4 * 12];

	if (!f) {
		fprintf(stderr, "gearwatch simulate: %s: cannot create: %s\n", path, strerror(errno));
		return GW_EXIT_FAILURE;
	}
	fputs("time_s", f);
	for (int s = 0; s < 2; s++)
		for (int ring = 0; ring < 2; ring++)
			for (int p = 1; p <= np; p++)
				fprintf(f, ",%s_%s_p%d_n_per_m", s ? "reaction" : "test",
					ring ? "ring" : "sun", p);
	fputc('\n', f);
	for (uint64_t i = 0; i < frames; i++) {
		const double t = (double)i / rate;

		gw_model_tvms(m, t, k);
		fprintf(f, "%.9g", t);
		for (int j = 0; j < 4 * np; j++)
			fprintf(f, ",%.6g", k[j]);
		fputc('\n', f);
	}
	if (fclose(f) != 0) {
		fprintf(stderr, "gearwatch simulate: %s: write error: %s\n", path, strerror(errno));
		return GW_EXIT_FAILURE;
	}
	return GW_EXIT_OK;
}

/* The sidecar from the config's channel map, with the simulation's settings added: readers
 * ignore keys they do not know. */
static int write_sidecar(const char *wav, const struct gw_config *cfg,
			 const struct simulate_args *a, double duration_s, double load_nm)
{
	struct gw_sidecar *sc = malloc(sizeof *sc);
	char path[4096], err[GW_ERR_MAX];
	int r = GW_EXIT_FAILURE;

	if (!sc)
		return GW_EXIT_FAILURE;
	gw_config_sidecar(cfg, a->sim.rate_hz, sc);
	snprintf(sc->condition, sizeof sc->condition, "%s", gw_condition_name(a->sim.condition));
	snprintf(sc->profile, sizeof sc->profile, "%s", a->profile);
	sc->has_start = true;
	sc->start_ms = a->start_ms;
	if (gw_sidecar_path_for(wav, path, sizeof path) < 0) {
		fprintf(stderr, "gearwatch simulate: %s: name too long for its sidecar\n", wav);
		goto out;
	}
	if (gw_sidecar_write(path, sc, err) < 0) {
		fprintf(stderr, "%s\n", err);
		goto out;
	}
	json_error_t jerr;
	json_t *root = json_load_file(path, 0, &jerr);
	const enum gw_condition c = a->sim.condition;

	if (!root) {
		fprintf(stderr, "gearwatch simulate: %s: cannot re-read: %s\n", path, jerr.text);
		goto out;
	}
	json_object_set_new(root, "generator", json_string("gearwatch simulate"));
	if (a->sim.model != GW_MODEL_TORSIONAL) /* torsional sidecars stay as they were */
		json_object_set_new(root, "model", json_string(gw_model_kind_name(a->sim.model)));
	json_object_set_new(root, "spall_severity", json_real(
		c == GW_COND_SPALL || c == GW_COND_COMBINED ? a->sim.spall_severity : 0.0));
	json_object_set_new(root, "crack_severity", json_real(
		c == GW_COND_CRACK || c == GW_COND_COMBINED ? a->sim.crack_severity : 0.0));
	json_object_set_new(root, "load_nm", json_real(load_nm));
	json_object_set_new(root, "duration_s", json_real(duration_s));
	json_object_set_new(root, "noise_g", json_real(a->sim.noise_g));
	json_object_set_new(root, "seed", json_integer((json_int_t)a->sim.seed));
	if (json_dump_file(root, path, JSON_INDENT(2) | JSON_REAL_PRECISION(10)) < 0)
		fprintf(stderr, "gearwatch simulate: %s: write error\n", path);
	else
		r = GW_EXIT_OK;
	json_decref(root);
out:
	free(sc);
	return r;
}

static int write_wav(const char *path, struct gw_model *m, double rate, uint64_t frames,
		     bool bar)
{
	const size_t nc = gw_model_channels(m);
	SF_INFO info = { .samplerate = (int)rate, .channels = (int)nc,
			 .format = SF_FORMAT_WAV | SF_FORMAT_FLOAT };
	float *buf = malloc(BLOCK_FRAMES * nc * sizeof *buf);
	SNDFILE *sf = NULL;
	int r = GW_EXIT_FAILURE;

	if (!buf) {
		fprintf(stderr, "gearwatch simulate: out of memory\n");
		return GW_EXIT_FAILURE;
	}
	sf = sf_open(path, SFM_WRITE, &info);
	if (!sf) {
		fprintf(stderr, "gearwatch simulate: %s: cannot create: %s\n", path,
			sf_strerror(NULL));
		goto out;
	}
	/* the PEAK chunk carries a time stamp: without it, same seed means the same bytes */
	sf_command(sf, SFC_SET_ADD_PEAK_CHUNK, NULL, SF_FALSE);
	for (uint64_t done = 0; done < frames;) {
		const size_t n = frames - done < BLOCK_FRAMES ? (size_t)(frames - done) : BLOCK_FRAMES;
		const int e = gw_model_run(m, buf, n);

		if (e < 0) {
			fprintf(stderr, "gearwatch simulate: the response diverged at t = %.3f s "
					"(check the [model] parameters)\n", gw_model_time_s(m));
			goto out;
		}
		if (sf_writef_float(sf, buf, (sf_count_t)n) != (sf_count_t)n) {
			fprintf(stderr, "gearwatch simulate: %s: write error: %s\n", path,
				sf_strerror(sf));
			goto out;
		}
		done += n;
		if (bar)
			progress((double)done, (double)frames);
	}
	r = GW_EXIT_OK;
out:
	if (sf && sf_close(sf) != 0 && r == 0) {
		fprintf(stderr, "gearwatch simulate: %s: cannot close\n", path);
		r = GW_EXIT_FAILURE;
	}
	free(buf);
	return r;
}

int gw_cmd_simulate(int argc, char **argv)
{
	struct simulate_args a = { .duration_s = NAN };
	struct gw_config cfg;
	struct gw_profile *profile = NULL;
	struct gw_model *m = NULL;
	struct gw_planar_params pp;
	char err[GW_ERR_MAX];
	int r = parse_args(argc, argv, &a);

	if (r >= 0)
		return r;
	r = gw_cli_load_config(a.config, &cfg);
	if (r)
		return r;
	if (!a.model_given)
		a.sim.model = cfg.model.kind;
	r = check_model(&a);
	if (r >= 0)
		return r;
	if (a.sim.model == GW_MODEL_PLANAR) {
		if (a.planar && gw_cli_check_input(a.planar))
			return GW_EXIT_FAILURE;
		if (gw_planar_params_for(cfg.path, a.planar, &pp, err) < 0) {
			fprintf(stderr, "gearwatch simulate: %s\n", err);
			return GW_EXIT_FAILURE;
		}
		a.sim.planar = &pp;
	}
	if (strncmp(a.profile, "csv:", 4) == 0 && a.profile[4] && gw_cli_check_input(a.profile + 4))
		return GW_EXIT_FAILURE;
	if (gw_profile_parse(a.profile, &profile, err) < 0) {
		fprintf(stderr, "gearwatch simulate: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	if (isnan(a.duration_s)) {
		a.duration_s = gw_profile_natural_duration_s(profile);
		if (!(a.duration_s > 0))
			a.duration_s = 10.0;
	}
	a.sim.profile = profile;
	r = GW_EXIT_FAILURE;
	if (gw_model_new(&cfg, &a.sim, &m, err) < 0) {
		fprintf(stderr, "gearwatch simulate: %s\n", err);
		goto out;
	}
	const uint64_t frames = (uint64_t)llround(a.duration_s * a.sim.rate_hz);

	if (a.out && gw_model_channels(m) == 0) {
		fprintf(stderr, "gearwatch simulate: %s: no [sensor.NAME] or [tacho] channels to "
				"simulate\n", cfg.path);
		goto out;
	}
	if (a.tvms && write_tvms(a.tvms, m, cfg.gearbox.n_planets, a.sim.rate_hz, frames))
		goto out;
	if (a.out) {
		const double load = isnan(a.sim.load_nm) ? cfg.model.load_nm : a.sim.load_nm;

		if (write_wav(a.out, m, a.sim.rate_hz, frames, isatty(STDERR_FILENO)))
			goto out;
		if (write_sidecar(a.out, &cfg, &a, a.duration_s, load))
			goto out;
	}
	r = GW_EXIT_OK;
out:
	gw_model_free(m);
	gw_profile_free(profile);
	return r;
}
