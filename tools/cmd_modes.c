/* gearwatch modes: natural frequencies of the rig model at mean mesh stiffness. */
#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>

#include "cli.h"
#include "commands.h"
#include "model.h"
#include "profile.h"

static const char usage_text[] =
	"usage: gearwatch modes [--config FILE] [--json]\n\n"
	"Eigen-analysis of the configured lumped-mass rig model at mean mesh stiffness: each\n"
	"natural frequency with the bodies that hold most of its kinetic energy, beside the\n"
	"structure modes of the transfer path ([structure] mode_hz, the rig's measured natural\n"
	"frequencies by default).\n\n"
	"  -c, --config FILE  configuration (default: the installed gearwatch.conf, else\n"
	"                     etc/gearwatch.conf of the source tree)\n"
	"  -j, --json         one JSON object: modes_hz (ascending, Hz), modes (each with its\n"
	"                     dominant bodies and their energy shares), structure_modes_hz\n"
	"  -h, --help         this text\n";

#define SHOWN_SHARE 0.10 /* bodies below 10 % of a mode's energy are not listed */

struct modes_args {
	const char *config;
	bool json;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct modes_args *a)
{
	static const struct option options[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "json", no_argument, NULL, 'j' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int opt;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "c:jh", options)) != -1) {
		switch (opt) {
		case 'c':
			a->config = optarg;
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
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	return -1;
}

static int run(const struct modes_args *a)
{
	struct gw_config cfg;
	struct gw_profile *profile = NULL;
	struct gw_model *m = NULL;
	struct gw_sim_opts o;
	char err[GW_ERR_MAX];
	double hz[GW_MODEL_MAX_DOF], *share = NULL;
	int r = gw_cli_load_config(a->config, &cfg);

	if (r)
		return r;
	r = GW_EXIT_FAILURE;
	gw_sim_opts_default(&o);
	if (gw_profile_parse("steady:0", &profile, err) < 0) {
		fprintf(stderr, "gearwatch modes: %s\n", err);
		goto out;
	}
	o.profile = profile;
	if (gw_model_new(&cfg, &o, &m, err) < 0) {
		fprintf(stderr, "gearwatch modes: %s\n", err);
		goto out;
	}
	const size_t n = gw_model_dof(m);

	share = malloc(n * n * sizeof *share);
	if (!share || gw_model_modes(m, hz, share) < 0) {
		fprintf(stderr, "gearwatch modes: eigen-analysis failed\n");
		goto out;
	}
	const struct gw_dlist *meas = &cfg.structure.mode_hz;

	if (a->json) {
		json_t *root = json_object(), *list = json_array(), *modes = json_array();
		json_t *ref = json_array();

		for (size_t j = 0; j < n; j++) {
			json_t *dom = json_array();

			json_array_append_new(list, json_real(hz[j]));
			for (size_t i = 0; i < n; i++)
				if (share[j * n + i] >= SHOWN_SHARE)
					json_array_append_new(dom, json_pack("{s:s,s:f}", "body",
						gw_model_dof_name(m, i), "share", share[j * n + i]));
			json_array_append_new(modes, json_pack("{s:f,s:o}", "hz", hz[j], "dominant", dom));
		}
		for (size_t i = 0; i < meas->n; i++)
			json_array_append_new(ref, json_real(meas->v[i]));
		json_object_set_new(root, "modes_hz", list);
		json_object_set_new(root, "modes", modes);
		json_object_set_new(root, "structure_modes_hz", ref);
		r = json_dumpf(root, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(8)) == 0 ? GW_EXIT_OK : GW_EXIT_FAILURE;
		putchar('\n');
		json_decref(root);
		goto out;
	}
	printf("natural frequencies of the lumped-mass model at mean mesh stiffness (%s)\n\n",
	       cfg.path);
	printf("  %4s %10s  %s\n", "mode", "Hz", "dominant bodies (share of kinetic energy)");
	for (size_t j = 0; j < n; j++) {
		printf("  %4zu %10.1f ", j + 1, hz[j]);
		for (size_t i = 0; i < n; i++)
			if (share[j * n + i] >= SHOWN_SHARE)
				printf(" %s %.0f%%", gw_model_dof_name(m, i), 100.0 * share[j * n + i]);
		putchar('\n');
	}
	printf("\nstructure modes of the transfer path ([structure] mode_hz):");
	for (size_t i = 0; i < meas->n; i++)
		printf(" %g", meas->v[i]);
	printf(" Hz\n");
	r = GW_EXIT_OK;
out:
	free(share);
	gw_model_free(m);
	gw_profile_free(profile);
	return r;
}

int gw_cmd_modes(int argc, char **argv)
{
	struct modes_args a = { 0 };
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
