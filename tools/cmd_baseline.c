/* gearwatch baseline learn: the healthy baseline from healthy recordings. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "diag/baseline.h"
#include "diag/dfeat.h"
#include "filerun.h"

static const char usage_text[] =
	"usage: gearwatch baseline learn FILE... [--config FILE] -o OUT.json\n"
	"                                [--bin-rpm RPM] [--skip-blocks N]\n\n"
	"Learn the healthy baseline from recordings of the healthy machine (WAV or any file\n"
	"libsndfile reads, with its sidecar JSON beside it when there is one): every analysis\n"
	"block's diagnostic features (sideband lines of one family only and envelope fault lines,\n"
	"dB re TSA RMS) give each feature's median and robust spread (1.4826 x MAD), in speed\n"
	"bins and over all speeds; the analysis's named features give medians for threshold\n"
	"alarms with over_baseline. gearwatchd reads the file from [baseline] path.\n\n"
	"  -c, --config FILE      configuration (gearbox, sensors, tacho, [analysis])\n"
	"  -o, --output FILE      the baseline (required)\n"
	"  -b, --bin-rpm RPM      speed bin width (default [diagnosis] bin_rpm, 100)\n"
	"  -s, --skip-blocks N    blocks dropped at the start of each file (start-up; default 1)\n"
	"  -h, --help             this text\n";

struct learn {
	struct gw_chanmap map;       /* the file's channel map */
	struct gw_rig rig;           /* the configuration's gearbox with it */
	struct gw_baseline_learner *l;
	struct gw_dvec *v;
	size_t skip, seen;
	int err;
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct learn *u = user;

	if (u->seen++ < u->skip || u->err)
		return;
	gw_dvec_from_result(r, &u->rig, u->v);
	u->err = gw_baseline_learner_add(u->l, u->v, r->features, r->n_features);
}

struct baseline_args {
	const char *config, *output;
	double bin_rpm, skip;
	char **files;
	int n_files;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct baseline_args *a)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' }, { "output", required_argument, NULL, 'o' },
		{ "bin-rpm", required_argument, NULL, 'b' },
		{ "skip-blocks", required_argument, NULL, 's' },
		{ "help", no_argument, NULL, 'h' }, { NULL, 0, NULL, 0 },
	};
	int c;

	if (argc >= 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
		fputs(usage_text, stdout);
		return GW_EXIT_OK;
	}
	if (argc < 2 || strcmp(argv[1], "learn") != 0)
		return gw_cli_usage_error("expected the action 'learn'");
	argc--;
	argv++;
	optind = 1;
	while ((c = gw_cli_getopt(argc, argv, "c:o:b:s:h", opts)) != -1) {
		switch (c) {
		case 'c': a->config = optarg; break;
		case 'o': a->output = optarg; break;
		case 'b':
			if (gw_cli_parse_double(optarg, &a->bin_rpm) < 0 || !(a->bin_rpm >= 1))
				return gw_cli_usage_error("--bin-rpm: expected rpm >= 1, got '%s'",
							  optarg);
			break;
		case 's':
			if (gw_cli_parse_double(optarg, &a->skip) < 0 || a->skip < 0 ||
			    a->skip != floor(a->skip))
				return gw_cli_usage_error("--skip-blocks: expected a whole number "
							  ">= 0, got '%s'", optarg);
			break;
		case 'h': fputs(usage_text, stdout); return GW_EXIT_OK;
		default: return GW_EXIT_USAGE;
		}
	}
	if (!a->output || optind >= argc)
		return gw_cli_usage_error("%s", a->output ? "no recording given" :
					  "-o OUT.json is required");
	a->files = argv + optind;
	a->n_files = argc - optind;
	return -1;
}

static int run(const struct baseline_args *a)
{
	struct gw_config cfg;
	struct learn u = { 0 };
	struct gw_baseline *h = NULL;
	char err[GW_ERR_MAX];
	int status = gw_cli_load_config(a->config, &cfg);

	if (status)
		return status;
	status = GW_EXIT_FAILURE;
	/* all of them before the first one's analysis, which takes a while */
	for (int i = 0; i < a->n_files; i++)
		if (gw_cli_check_input(a->files[i]))
			return status;
	u.v = malloc(sizeof *u.v);
	if (!u.v || gw_baseline_learner_new(&cfg.gearbox, isnan(a->bin_rpm) ? cfg.diagnosis.bin_rpm :
					   a->bin_rpm, &u.l) < 0) {
		fprintf(stderr, "gearwatch baseline: out of memory\n");
		goto cleanup;
	}
	u.skip = (size_t)a->skip;
	for (int i = 0; i < a->n_files; i++) {
		const char *file = a->files[i];
		size_t blocks = 0;

		u.seen = 0;
		if (gw_filerun_analyze_file(file, &cfg, &u.map, &u.rig, on_result,
					    &u,
					&blocks))
			goto cleanup;
		if (u.err) {
			fprintf(stderr, "gearwatch baseline: out of memory\n");
			goto cleanup;
		}
		if (blocks <= u.skip)
			fprintf(stderr, "gearwatch baseline: warning: %s gave %zu analysis block(s), "
				"none after the %zu skipped\n", file, blocks, u.skip);
	}
	if (gw_baseline_learner_finish(u.l, &h) < 0) {
		fprintf(stderr, "gearwatch baseline: no analysis block to learn from (each needs %g "
			"carrier revolutions of tracked speed)\n", cfg.analysis.block_carrier_revs);
		goto cleanup;
	}
	if (gw_baseline_save(h, a->output, err) < 0) {
		fprintf(stderr, "gearwatch baseline: %s\n", err);
		goto cleanup;
	}
	fprintf(stderr, "gearwatch baseline: %zu blocks learned, written to %s\n",
		gw_baseline_blocks(h), a->output);
	status = GW_EXIT_OK;
cleanup:
	gw_baseline_free(h);
	gw_baseline_learner_free(u.l);
	free(u.v);
	return status;
}

int gw_cmd_baseline(int argc, char **argv)
{
	struct baseline_args a = { .bin_rpm = NAN, .skip = 1 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
