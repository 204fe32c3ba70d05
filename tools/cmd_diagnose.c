/* gearwatch diagnose: the daemon's diagnosis and alarm state, offline, over recordings. */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "diag/alarmstate.h"
#include "diag/baseline.h"
#include "diag/dfeat.h"
#include "diag/diagnosis.h"
#include "diag/signature.h"
#include "filerun.h"

static const char usage_text[] =
	"usage: gearwatch diagnose FILE... [--config FILE] [--baseline FILE]\n"
	"                          [--signatures FILE] [--json]\n\n"
	"Run the analysis, the diagnosis and the alarm state machine of gearwatchd over\n"
	"recordings (with their sidecar JSON when there is one) and print one line per analysis\n"
	"block: time, speed, status, the evidence (robust z) for sun, planet and ring, the alarm\n"
	"state and the faults with severity and confidence; the last line sums up the file.\n"
	"Each file starts from an ok state.\n\n"
	"  -c, --config FILE      configuration ([diagnosis] thresholds)\n"
	"  -b, --baseline FILE    healthy baseline (default [baseline] path; none: compare with\n"
	"                         the model's healthy signature)\n"
	"  -s, --signatures FILE  signatures (default [signatures] path, else signatures.json\n"
	"                         beside the configuration, as gearwatchd)\n"
	"  -j, --json             one JSON object per block\n"
	"  -h, --help             this text\n";

struct diag_run {
	struct gw_chanmap map;       /* the file's channel map */
	struct gw_rig rig;           /* the configuration's gearbox with it */
	struct gw_diag *d;
	struct gw_alarmstate *as;
	struct gw_dvec *v;
	struct gw_diag_result res;
	bool json;
	enum gw_level worst;
	char worst_faults[160];
	size_t not_learned;          /* blocks at a speed the baseline has not learned */
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct diag_run *u = user;
	const struct gw_diag_result *res = &u->res;
	char faults[160] = "";
	size_t used = 0;

	gw_dvec_from_result(r, &u->rig, u->v);
	gw_diag_block(u->d, u->v, &u->res);
	gw_alarmstate_update(u->as, res->score);
	u->not_learned += res->status == GW_DIAG_NOT_LEARNED;
	const enum gw_level st = gw_alarmstate_state(u->as);

	for (size_t i = 0; i < res->n_faults && used < sizeof faults; i++)
		used += (size_t)snprintf(faults + used, sizeof faults - used, "%s%s", i ? "+" : "",
					 gw_dgroup_name(res->fault[i].component));
	if (st > u->worst) {
		u->worst = st;
		snprintf(u->worst_faults, sizeof u->worst_faults, "%s", faults);
	}
	if (u->json) {
		json_t *o = gw_diag_status_json(res);

		json_object_set_new(o, "block", json_integer((json_int_t)r->block));
		json_object_set_new(o, "t_end_s", json_real(r->t_end_s));
		json_object_set_new(o, "state", json_string(gw_level_name(st)));
		json_object_set_new(o, "faults", gw_diag_faults_json(res));
		char *s = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(5));

		if (s)
			puts(s);
		free(s);
		json_decref(o);
		return;
	}
	printf("%4llu %7.1f s %6.0f rpm  %-12s", (unsigned long long)r->block, r->t_end_s,
	       r->rpm_mean, gw_diag_status_name(res->status));
	for (int g = 0; g < GW_DGROUP_COUNT; g++) {
		static const int order[GW_DGROUP_COUNT] = { GW_DGROUP_SUN, GW_DGROUP_PLANET,
							    GW_DGROUP_RING };
		const double z = res->z[order[g]];

		if (isfinite(z))
			printf(" %s %6.1f", gw_dgroup_name((enum gw_dgroup)order[g]), z);
		else
			printf(" %s %6s", gw_dgroup_name((enum gw_dgroup)order[g]), "-");
	}
	printf("  %-6s", gw_level_name(st));
	for (size_t i = 0; i < res->n_faults; i++) {
		char text[128];

		gw_diag_fault_text(&res->fault[i], text, sizeof text);
		printf(" %s", text);
	}
	if (res->status != GW_DIAG_DIAGNOSED)
		printf(" (%s)", res->reason);
	putchar('\n');
}

struct diagnose_args {
	const char *config, *baseline, *signatures;
	bool json;
	char **files;
	int n_files;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct diagnose_args *a)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "baseline", required_argument, NULL, 'b' },
		{ "signatures", required_argument, NULL, 's' }, { "json", no_argument, NULL, 'j' },
		{ "help", no_argument, NULL, 'h' }, { NULL, 0, NULL, 0 },
	};
	int c;

	optind = 1;
	while ((c = gw_cli_getopt(argc, argv, "c:b:s:jh", opts)) != -1) {
		switch (c) {
		case 'c': a->config = optarg; break;
		case 'b': a->baseline = optarg; break;
		case 's': a->signatures = optarg; break;
		case 'j': a->json = true; break;
		case 'h': fputs(usage_text, stdout); return GW_EXIT_OK;
		default: return GW_EXIT_USAGE;
		}
	}
	if (optind >= argc)
		return gw_cli_usage_error("no recording given");
	a->files = argv + optind;
	a->n_files = argc - optind;
	return -1;
}

/* One recording from an ok state: its blocks, then its worst state. */
static int diagnose_file(struct diag_run *u, const struct gw_config *cfg, const char *file)
{
	struct gw_alarmstate_opts ao;

	gw_diagnosis_alarm_opts(&cfg->diagnosis, &ao);
	gw_alarmstate_free(u->as);
	u->as = NULL;
	if (gw_alarmstate_new(&ao, &u->as) < 0) {
		fprintf(stderr, "gearwatch diagnose: bad [diagnosis] thresholds\n");
		return GW_EXIT_FAILURE;
	}
	u->worst = GW_LEVEL_OK;
	u->worst_faults[0] = 0;
	u->not_learned = 0;
	if (gw_filerun_analyze_file(file, cfg, &u->map, &u->rig, on_result, u, NULL))
		return GW_EXIT_FAILURE;
	if (!u->json && u->not_learned)
		printf("%s: worst state %s%s%s (reference %s; %zu block%s not learned at %s "
		       "speed)\n", file, gw_level_name(u->worst), u->worst_faults[0] ? ", " : "",
		       u->worst_faults, gw_diag_reference(u->d), u->not_learned,
		       u->not_learned == 1 ? "" : "s", u->not_learned == 1 ? "its" : "their");
	else if (!u->json)
		printf("%s: worst state %s%s%s (reference %s)\n", file, gw_level_name(u->worst),
		       u->worst_faults[0] ? ", " : "", u->worst_faults, gw_diag_reference(u->d));
	return GW_EXIT_OK;
}

static int run(const struct diagnose_args *a)
{
	const char *bpath = a->baseline, *spath = a->signatures;
	char sig_path[4200];
	struct gw_config cfg;
	struct gw_baseline *base = NULL;
	struct gw_signatures *sig = NULL;
	struct diag_run u = { .json = a->json };
	char err[GW_ERR_MAX];
	int status = gw_cli_load_config(a->config, &cfg);

	if (status)
		return status;
	status = GW_EXIT_FAILURE;
	if (!bpath && cfg.baseline_path[0])
		bpath = cfg.baseline_path;
	/* the daemon's choice: [signatures] path, or signatures.json beside the configuration */
	gw_config_signatures_path(&cfg, sig_path, sizeof sig_path);
	if (!spath && sig_path[0])
		spath = sig_path;
	/* every input before the first recording's analysis, which takes a while */
	if ((bpath && gw_cli_check_input(bpath)) || (spath && gw_cli_check_input(spath)))
		goto cleanup;
	for (int i = 0; i < a->n_files; i++)
		if (gw_cli_check_input(a->files[i]))
			goto cleanup;
	if (bpath && gw_baseline_load(bpath, &cfg.gearbox, &base, err) < 0) {
		fprintf(stderr, "gearwatch diagnose: %s\n", err);
		goto cleanup;
	}
	if (spath && gw_sig_load(spath, &cfg.gearbox, &sig, err) < 0) {
		fprintf(stderr, "gearwatch diagnose: %s\n", err);
		goto cleanup;
	}
	/* offline, a recording's samples are taken to clip where a live source of the
	 * configuration would (float recordings of a replay configuration never do) */
	if (gw_diag_new(&cfg.diagnosis, gw_config_full_scale_v(&cfg, false), base, sig, &u.d,
			err) < 0) {
		fprintf(stderr, "gearwatch diagnose: %s\n", err);
		goto cleanup;
	}
	u.v = malloc(sizeof *u.v);
	if (!u.v) {
		fprintf(stderr, "gearwatch diagnose: out of memory\n");
		goto cleanup;
	}
	for (int i = 0; i < a->n_files; i++)
		if ((status = diagnose_file(&u, &cfg, a->files[i])) != GW_EXIT_OK)
			goto cleanup;
	status = GW_EXIT_OK;
cleanup:
	gw_alarmstate_free(u.as);
	free(u.v);
	gw_diag_free(u.d);
	gw_sig_free(sig);
	gw_baseline_free(base);
	return status;
}

int gw_cmd_diagnose(int argc, char **argv)
{
	struct diagnose_args a = { 0 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
