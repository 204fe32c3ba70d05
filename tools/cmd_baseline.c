/* gearwatch baseline learn: the speed-aware healthy baseline from healthy recordings;
 * gearwatch baseline show: the speed bins a baseline has learned. */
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
	"                                [--bin-rpm RPM] [--skip-blocks N]\n"
	"       gearwatch baseline show FILE [--config FILE]\n\n"
	"learn: the healthy baseline from recordings of the healthy machine (WAV or any file\n"
	"libsndfile reads, with its sidecar JSON beside it when there is one), steady,\n"
	"fluctuating and run-up or coast-down alike: every analysis block's diagnostic features\n"
	"(sideband lines of one family only and envelope fault lines, in orders, dB re TSA RMS)\n"
	"give each feature's median and robust spread (1.4826 x MAD) per bin of its mean speed\n"
	"and its length in carrier revolutions (a sweep's short blocks read their lines\n"
	"otherwise). A block whose speed range is wider than a bin is skipped and counted. A bin\n"
	"with at least 3 blocks is learned; a block at a speed and length whose bin is not\n"
	"learned is diagnosed as not learned at this speed. The analysis's named features give medians for threshold\n"
	"alarms with over_baseline. gearwatchd reads the file from [baseline] path. Prints the\n"
	"bins with their block counts.\n"
	"show: the bins of a baseline file, their lengths, block counts and which are learned.\n\n"
	"  -c, --config FILE      configuration (gearbox, sensors, tacho, [analysis])\n"
	"  -o, --output FILE      the baseline (required with learn)\n"
	"  -b, --bin-rpm RPM      speed bin width (default [diagnosis] bin_rpm, 100)\n"
	"  -s, --skip-blocks N    blocks dropped at the start of each file (start-up; default 1)\n"
	"  -h, --help             this text\n";

struct learn {
	struct gw_chanmap map;       /* the file's channel map */
	struct gw_rig rig;           /* the configuration's gearbox with it */
	struct gw_baseline_learner *l;
	struct gw_dvec *v;
	size_t skip, seen, skipped_span;
	int err;
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct learn *u = user;
	int st;

	if (u->seen++ < u->skip || u->err)
		return;
	gw_dvec_from_result(r, &u->rig, u->v);
	st = gw_baseline_learner_add(u->l, u->v, r->features, r->n_features);
	if (st == GW_BASELINE_SKIPPED)
		u->skipped_span++;
	else if (st < 0)
		u->err = st;
}

/* The bins of h, one line each, then the learned speeds. */
static int print_bins(const struct gw_baseline *h, FILE *out)
{
	struct gw_baseline_bin_info *bins;
	char learned[512];
	const size_t n = gw_baseline_bins(h, NULL, 0);

	bins = malloc((n ? n : 1) * sizeof *bins);
	if (!bins)
		return -ENOMEM;
	gw_baseline_bins(h, bins, n);
	fprintf(out, "  %-15s %12s %-7s %7s\n", "bin (rpm)", "carrier revs", "speed", "blocks");
	for (size_t i = 0; i < n; i++) {
		char range[48], revs[24] = "-";
		const char *speed = bins[i].varying ? "varying" : "steady";

		snprintf(range, sizeof range, "%.0f-%.0f", bins[i].rpm_lo, bins[i].rpm_hi);
		if (bins[i].carrier_revs > 0)
			snprintf(revs, sizeof revs, "%g", bins[i].carrier_revs);
		if (bins[i].learned)
			fprintf(out, "  %-15s %12s %-7s %7zu  learned\n", range, revs, speed,
				bins[i].blocks);
		else
			fprintf(out, "  %-15s %12s %-7s %7zu  not learned (fewer than %d blocks)\n",
				range, revs, speed, bins[i].blocks, GW_BASELINE_MIN_BLOCKS);
	}
	gw_baseline_learned_text(h, learned, sizeof learned);
	fprintf(out, "learned speeds: %s\n", learned);
	free(bins);
	return 0;
}

struct baseline_args {
	const char *config, *output;
	bool show;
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
	if (argc < 2 || (strcmp(argv[1], "learn") != 0 && strcmp(argv[1], "show") != 0))
		return gw_cli_usage_error("expected the action 'learn' or 'show'");
	a->show = strcmp(argv[1], "show") == 0;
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
	if (a->show) {
		if (optind + 1 != argc)
			return gw_cli_usage_error("show: expected one baseline file");
		if (a->output || !isnan(a->bin_rpm))
			return gw_cli_usage_error("show: -o and --bin-rpm are for learn");
	} else if (!a->output || optind >= argc) {
		return gw_cli_usage_error("%s", a->output ? "no recording given" :
					  "-o OUT.json is required");
	}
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
		u.skipped_span = 0;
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
		else
			fprintf(stderr, "gearwatch baseline: %s: %zu blocks, %zu learned, %zu skipped "
				"(speed range wider than a bin), %zu dropped at the start\n", file,
				blocks, blocks - u.skip - u.skipped_span, u.skipped_span, u.skip);
	}
	if (gw_baseline_learner_finish(u.l, &h) < 0) {
		fprintf(stderr, "gearwatch baseline: no analysis block to learn from (each needs %g "
			"carrier revolutions of tracked speed, within a speed range of one bin)\n",
			cfg.analysis.block_carrier_revs);
		goto cleanup;
	}
	if (gw_baseline_save(h, a->output, err) < 0) {
		fprintf(stderr, "gearwatch baseline: %s\n", err);
		goto cleanup;
	}
	fprintf(stderr, "gearwatch baseline: %zu blocks learned, %zu skipped, bins of %g rpm, "
		"written to %s\n", gw_baseline_blocks(h), gw_baseline_skipped(h),
		gw_baseline_bin_rpm(h), a->output);
	if (print_bins(h, stderr) < 0) {
		fprintf(stderr, "gearwatch baseline: out of memory\n");
		goto cleanup;
	}
	status = GW_EXIT_OK;
cleanup:
	gw_baseline_free(h);
	gw_baseline_learner_free(u.l);
	free(u.v);
	return status;
}

static int show(const struct baseline_args *a)
{
	struct gw_config cfg;
	struct gw_baseline *h = NULL;
	char err[GW_ERR_MAX];
	const char *path = a->files && a->n_files == 1 ? a->files[0] : NULL;
	int status;

	if (!path)
		return GW_EXIT_USAGE;
	status = gw_cli_load_config(a->config, &cfg);
	if (status)
		return status;
	if (gw_cli_check_input(path))
		return GW_EXIT_FAILURE;
	if (gw_baseline_load(path, &cfg.gearbox, &h, err) < 0) {
		fprintf(stderr, "gearwatch baseline: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	printf("%s: version %d, %zu blocks learned, %zu skipped (speed range wider than a bin), "
	       "bins of %g rpm\n", path, gw_baseline_version(h), gw_baseline_blocks(h),
	       gw_baseline_skipped(h), gw_baseline_bin_rpm(h));
	status = print_bins(h, stdout) < 0 ? GW_EXIT_FAILURE : GW_EXIT_OK;
	gw_baseline_free(h);
	return status;
}

int gw_cmd_baseline(int argc, char **argv)
{
	struct baseline_args a = { .bin_rpm = NAN, .skip = 1 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : a.show ? show(&a) : run(&a);
}
