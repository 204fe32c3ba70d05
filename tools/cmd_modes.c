/* gearwatch modes: natural frequencies of the rig model at mean mesh stiffness. */
#include <getopt.h>
#include <math.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "model.h"
#include "planar.h"
#include "profile.h"

static const char usage_text[] =
	"usage: gearwatch modes [--config FILE] [--model M] [--planar-params FILE] [--json]\n"
	"                       [--fit]\n\n"
	"Eigen-analysis of the configured lumped-mass rig model at mean mesh stiffness: each\n"
	"natural frequency with the bodies that hold most of its kinetic energy and how they\n"
	"move, beside the rig's measured natural frequencies ([structure] mode_hz, seed Table 3).\n\n"
	"  -c, --config FILE     configuration (default: the installed gearwatch.conf, else\n"
	"                        etc/gearwatch.conf of the source tree)\n"
	"  -m, --model M         planar (36 DOF, docs/theory.md 4) or torsional (12 DOF);\n"
	"                        default: the configuration's [model] kind, planar\n"
	"  -P, --planar-params FILE  the planar model's parameters (default: model-planar.conf\n"
	"                        beside the configuration, else the built-in fitted values)\n"
	"  -j, --json            one JSON object: modes_hz (ascending, Hz), modes (each with its\n"
	"                        motion and dominant bodies: share of kinetic energy, motion),\n"
	"                        structure_modes_hz\n"
	"      --fit             planar: identify the bearing and support stiffnesses from the\n"
	"                        measured frequencies (least squares in log stiffness, each\n"
	"                        measured mode matched to the nearest model mode) and print the\n"
	"                        values, the mode map and the residuals\n"
	"  -h, --help            this text\n";

#define SHOWN_SHARE 0.10 /* bodies below 10 % of a mode's energy are not listed */

struct modes_args {
	const char *config, *planar;
	enum gw_model_kind model;
	bool json, fit, model_given;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct modes_args *a)
{
	static const struct option options[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "json", no_argument, NULL, 'j' },
		{ "model", required_argument, NULL, 'm' },
		{ "planar-params", required_argument, NULL, 'P' },
		{ "fit", no_argument, NULL, 'F' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int opt;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "c:jm:P:h", options)) != -1) {
		switch (opt) {
		case 'c':
			a->config = optarg;
			break;
		case 'j':
			a->json = true;
			break;
		case 'm':
			if (gw_model_kind_parse(optarg, &a->model) < 0)
				return gw_cli_usage_error("--model expects torsional or planar, got '%s'", optarg);
			a->model_given = true;
			break;
		case 'P':
			a->planar = optarg;
			break;
		case 'F':
			a->fit = true;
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

/* Once the configuration has said which model runs (an exit status, or -1 to go on). */
static int check_model(const struct modes_args *a)
{
	if (a->planar && a->model != GW_MODEL_PLANAR)
		return gw_cli_usage_error("--planar-params needs the planar model (--model planar "
					  "or [model] kind = planar)");
	if (a->fit && a->model != GW_MODEL_PLANAR)
		return gw_cli_usage_error("--fit needs the planar model");
	return -1;
}

/* The model of a's kind at rest (steady:0: mean mesh stiffness does not need a speed). */
static int build(const struct gw_config *cfg, const struct modes_args *a,
		 const struct gw_planar_params *pp, struct gw_profile *profile, struct gw_model **m,
		 char err[GW_ERR_MAX])
{
	struct gw_sim_opts o;

	gw_sim_opts_default(&o);
	o.profile = profile;
	o.model = a->model;
	o.planar = pp;
	return gw_model_new(cfg, &o, m, err);
}

/* A DOF's body and whether it is a translation: the planar model names them
 * "stage.body.x|y|u|zeta|eta", the torsional "stage.body" (a rotation). */
static size_t body_of(const char *name, bool *translation)
{
	const char *dot = strrchr(name, '.'), *first = strchr(name, '.');

	*translation = false;
	if (!dot || dot == first)
		return strlen(name);
	*translation = strcmp(dot, ".u") != 0;
	return (size_t)(dot - name);
}

struct body_share {
	char name[32];
	double share, translation;
};

/* Mode j's energy by body, largest first; the number of bodies. */
static size_t bodies_of(const struct gw_model *m, const double *share, size_t j,
			struct body_share *out)
{
	const size_t n = gw_model_dof(m);
	size_t nb = 0;

	for (size_t i = 0; i < n; i++) {
		bool tr;
		const char *name = gw_model_dof_name(m, i);
		const size_t len = body_of(name, &tr);
		size_t b;

		for (b = 0; b < nb; b++)
			if (strlen(out[b].name) == len && strncmp(out[b].name, name, len) == 0)
				break;
		if (b == nb) {
			snprintf(out[b].name, sizeof out[b].name, "%.*s", (int)len, name);
			out[b].share = out[b].translation = 0;
			nb++;
		}
		out[b].share += share[j * n + i];
		if (tr)
			out[b].translation += share[j * n + i];
	}
	for (size_t i = 1; i < nb; i++)
		for (size_t k = i; k > 0 && out[k].share > out[k - 1].share; k--) {
			const struct body_share t = out[k];

			out[k] = out[k - 1];
			out[k - 1] = t;
		}
	return nb;
}

static const char *motion_word(double translation_share)
{
	return translation_share > 0.75 ? "translation" : translation_share < 0.25 ? "rotation"
										   : "mixed";
}

/* The measured frequencies each matched to the nearest model mode (distinct modes, in
 * ascending order of the measured ones); the sum of squared relative residuals. */
static double match(const double *hz, size_t n, const struct gw_dlist *meas, size_t *idx)
{
	double sum = 0;
	bool used[GW_MODEL_MAX_DOF] = { false };

	for (size_t i = 0; i < meas->n; i++) {
		size_t best = 0;
		double d = INFINITY;

		for (size_t j = 0; j < n; j++)
			if (!used[j] && fabs(hz[j] - meas->v[i]) < d) {
				d = fabs(hz[j] - meas->v[i]);
				best = j;
			}
		used[best] = true;
		idx[i] = best;
		sum += (d / meas->v[i]) * (d / meas->v[i]);
	}
	return sum;
}

/* The identified stiffnesses: bearings and supports, N/m. */
#define FIT_N 5
static double *fit_param(struct gw_planar_params *pp, int i)
{
	double *f[FIT_N] = { &pp->k_sun_bearing, &pp->k_carrier_bearing, &pp->k_planet_bearing,
			     &pp->k_ring_test, &pp->k_ring_reaction };

	return f[i];
}

static const char *const fit_name[FIT_N] = {
	"k_sun_bearing_n_per_m", "k_carrier_bearing_n_per_m", "k_planet_bearing_n_per_m",
	"k_ring_test_n_per_m", "k_ring_reaction_n_per_m",
};

/* Plausible bounds (N/m): rolling bearings and bolted supports of this size, 1e7-1e10. */
#define FIT_LO 16.118 /* ln 1e7 */
#define FIT_HI 23.026 /* ln 1e10 */

static double fit_cost(const struct gw_config *cfg, const struct modes_args *a,
		       struct gw_planar_params *pp, const double *x, struct gw_profile *prof)
{
	char err[GW_ERR_MAX];
	struct gw_model *m = NULL;
	double hz[GW_MODEL_MAX_DOF], pen = 0;
	size_t idx[GW_DLIST_MAX] = { 0 };

	for (int i = 0; i < FIT_N; i++) {
		const double xi = fmin(FIT_HI, fmax(FIT_LO, x[i]));

		pen += (x[i] - xi) * (x[i] - xi);
		*fit_param(pp, i) = exp(xi);
	}
	if (build(cfg, a, pp, prof, &m, err) < 0 || gw_model_modes(m, hz, NULL) < 0) {
		gw_model_free(m);
		return 1e9;
	}
	const double c = match(hz, gw_model_dof(m), &cfg->structure.mode_hz, idx);

	gw_model_free(m);
	return c + pen;
}

/* Nelder-Mead in log stiffness from the current values; a few restarts. */
static void fit(const struct gw_config *cfg, const struct modes_args *a,
		struct gw_planar_params *pp, struct gw_profile *prof)
{
	double x[FIT_N + 1][FIT_N], fx[FIT_N + 1];

	for (int restart = 0; restart < 2; restart++) {
		for (int i = 0; i < FIT_N; i++)
			x[0][i] = log(*fit_param(pp, i));
		for (int v = 1; v <= FIT_N; v++) {
			memcpy(x[v], x[0], sizeof x[0]);
			x[v][v - 1] += 0.7;
		}
		for (int v = 0; v <= FIT_N; v++)
			fx[v] = fit_cost(cfg, a, pp, x[v], prof);
		for (int it = 0; it < 600; it++) {
			int hi = 0, lo = 0, nh = 0;

			for (int v = 1; v <= FIT_N; v++) {
				if (fx[v] > fx[hi])
					hi = v;
				if (fx[v] < fx[lo])
					lo = v;
			}
			nh = hi == 0 ? 1 : 0;
			for (int v = 0; v <= FIT_N; v++)
				if (v != hi && fx[v] > fx[nh])
					nh = v;
			double cen[FIT_N] = { 0 }, xr[FIT_N], xe[FIT_N];

			for (int v = 0; v <= FIT_N; v++)
				if (v != hi)
					for (int i = 0; i < FIT_N; i++)
						cen[i] += x[v][i] / FIT_N;
			for (int i = 0; i < FIT_N; i++)
				xr[i] = cen[i] + (cen[i] - x[hi][i]);
			const double fr = fit_cost(cfg, a, pp, xr, prof);

			if (fr < fx[lo]) {
				for (int i = 0; i < FIT_N; i++)
					xe[i] = cen[i] + 2.0 * (cen[i] - x[hi][i]);
				const double fe = fit_cost(cfg, a, pp, xe, prof);

				memcpy(x[hi], fe < fr ? xe : xr, sizeof xr);
				fx[hi] = fe < fr ? fe : fr;
			} else if (fr < fx[nh]) {
				memcpy(x[hi], xr, sizeof xr);
				fx[hi] = fr;
			} else {
				for (int i = 0; i < FIT_N; i++)
					xr[i] = cen[i] + 0.5 * (x[hi][i] - cen[i]);
				const double fc = fit_cost(cfg, a, pp, xr, prof);

				if (fc < fx[hi]) {
					memcpy(x[hi], xr, sizeof xr);
					fx[hi] = fc;
				} else {
					for (int v = 0; v <= FIT_N; v++)
						if (v != lo) {
							for (int i = 0; i < FIT_N; i++)
								x[v][i] = x[lo][i] + 0.5 * (x[v][i] - x[lo][i]);
							fx[v] = fit_cost(cfg, a, pp, x[v], prof);
						}
				}
			}
		}
		int best = 0;

		for (int v = 1; v <= FIT_N; v++)
			if (fx[v] < fx[best])
				best = v;
		fit_cost(cfg, a, pp, x[best], prof);
	}
}

static int run(struct modes_args *a)
{
	struct gw_config cfg;
	struct gw_planar_params pp;
	struct gw_profile *profile = NULL;
	struct gw_model *m = NULL;
	char err[GW_ERR_MAX];
	double hz[GW_MODEL_MAX_DOF], *share = NULL;
	struct body_share bodies[GW_MODEL_MAX_DOF];
	int r = gw_cli_load_config(a->config, &cfg);

	if (r)
		return r;
	if (!a->model_given)
		a->model = cfg.model.kind;
	r = check_model(a);
	if (r >= 0)
		return r;
	r = GW_EXIT_FAILURE;
	if (a->planar && gw_cli_check_input(a->planar))
		return GW_EXIT_FAILURE;
	gw_planar_params_default(&pp);
	/* the torsional model reads no planar file: a broken one beside the config is not its */
	if (a->model == GW_MODEL_PLANAR && gw_planar_params_for(cfg.path, a->planar, &pp, err) < 0) {
		fprintf(stderr, "gearwatch modes: %s\n", err);
		return GW_EXIT_FAILURE;
	}
	if (gw_profile_parse("steady:0", &profile, err) < 0) {
		fprintf(stderr, "gearwatch modes: %s\n", err);
		goto out;
	}
	if (a->fit)
		fit(&cfg, a, &pp, profile);
	if (build(&cfg, a, &pp, profile, &m, err) < 0) {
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
	size_t idx[GW_DLIST_MAX] = { 0 };
	const double cost = match(hz, n, meas, idx);

	if (a->json) {
		json_t *root = json_object(), *list = json_array(), *modes = json_array();
		json_t *ref = json_array(), *map = json_array();

		for (size_t j = 0; j < n; j++) {
			json_t *dom = json_array();
			const size_t nb = bodies_of(m, share, j, bodies);
			double tr = 0;

			json_array_append_new(list, json_real(hz[j]));
			for (size_t b = 0; b < nb; b++) {
				tr += bodies[b].translation;
				if (bodies[b].share >= SHOWN_SHARE)
					json_array_append_new(dom, json_pack("{s:s,s:f,s:s}", "body",
						bodies[b].name, "share", bodies[b].share, "motion",
						motion_word(bodies[b].translation / bodies[b].share)));
			}
			json_array_append_new(modes, json_pack("{s:f,s:s,s:o}", "hz", hz[j], "motion",
							       motion_word(tr), "dominant", dom));
		}
		for (size_t i = 0; i < meas->n; i++) {
			json_array_append_new(ref, json_real(meas->v[i]));
			json_array_append_new(map, json_pack("{s:f,s:i,s:f,s:f}", "measured_hz", meas->v[i],
				"mode", (int)idx[i] + 1, "model_hz", hz[idx[i]], "residual_pct",
				100.0 * (hz[idx[i]] - meas->v[i]) / meas->v[i]));
		}
		json_object_set_new(root, "model", json_string(gw_model_kind_name(a->model)));
		json_object_set_new(root, "modes_hz", list);
		json_object_set_new(root, "modes", modes);
		json_object_set_new(root, "structure_modes_hz", ref);
		json_object_set_new(root, "measured_match", map);
		if (gw_model_planar(m)) {
			const struct gw_planar *pl = gw_model_planar(m);
			const struct gw_planar_geometry *g = gw_planar_geom(pl);

			json_object_set_new(root, "geometry", json_pack(
				"{s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f,s:f}", "centre_distance_mm", g->a_m * 1e3,
				"op_angle_sp_deg", g->alpha_s * 180 / M_PI, "op_angle_rp_deg",
				g->alpha_r * 180 / M_PI, "shift_sun", g->shift_sun, "shift_ring", g->shift_ring,
				"contact_ratio_sp", g->eps_sp, "contact_ratio_rp", g->eps_rp, "pitch_sp_cycles",
				g->pitch_sp, "pitch_rp_cycles", g->pitch_rp, "ring_sun_phase_cycles",
				g->ring_sun_phase));
			json_object_set_new(root, "kept_mode_hz", json_real(gw_planar_kept_mode_hz(pl)));
		}
		if (a->fit) {
			json_t *fitted = json_object();

			for (int i = 0; i < FIT_N; i++)
				json_object_set_new(fitted, fit_name[i], json_real(*fit_param(&pp, i)));
			json_object_set_new(root, "fitted", fitted);
		}
		r = json_dumpf(root, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(8)) == 0 ? GW_EXIT_OK : GW_EXIT_FAILURE;
		putchar('\n');
		json_decref(root);
		goto out;
	}
	printf("natural frequencies of the %s lumped-mass model at mean mesh stiffness (%s)\n\n",
	       gw_model_kind_name(a->model), cfg.path);
	printf("  %4s %10s  %s\n", "mode", "Hz", "dominant bodies (share of kinetic energy, motion)");
	for (size_t j = 0; j < n; j++) {
		const size_t nb = bodies_of(m, share, j, bodies);

		printf("  %4zu %10.1f ", j + 1, hz[j]);
		for (size_t b = 0; b < nb; b++)
			if (bodies[b].share >= SHOWN_SHARE)
				printf(" %s %.0f%% %s", bodies[b].name, 100.0 * bodies[b].share,
				       motion_word(bodies[b].translation / bodies[b].share));
		putchar('\n');
	}
	if (gw_model_planar(m)) {
		const struct gw_planar *pl = gw_model_planar(m);
		const struct gw_planar_geometry *g = gw_planar_geom(pl);

		printf("\ngeometry: centre distance %.3f mm, operating pressure angles %.4f (sun-planet) "
		       "and %.4f deg (ring-planet), profile shifts sun %+.4f ring %+.4f (planet 0), "
		       "contact ratios %.4f and %.4f, pitch points %.3f and %.3f cycles after "
		       "engagement, ring mesh %.3f cycles ahead of the sun mesh\n",
		       g->a_m * 1e3, g->alpha_s * 180 / M_PI, g->alpha_r * 180 / M_PI, g->shift_sun,
		       g->shift_ring, g->eps_sp, g->eps_rp, g->pitch_sp, g->pitch_rp, g->ring_sun_phase);
		printf("modes up to %.1f Hz integrated exactly, the rest quasi-static\n",
		       gw_planar_kept_mode_hz(pl));
	}
	printf("\nmeasured natural frequencies ([structure] mode_hz) and the nearest model modes:\n");
	for (size_t i = 0; i < meas->n; i++)
		printf("  %6g Hz  mode %2zu %8.1f Hz  %+6.2f %%\n", meas->v[i], idx[i] + 1, hz[idx[i]],
		       100.0 * (hz[idx[i]] - meas->v[i]) / meas->v[i]);
	printf("  rms residual %.2f %%\n", 100.0 * sqrt(cost / (meas->n ? (double)meas->n : 1.0)));
	if (a->fit) {
		printf("\nfitted (%s):\n", a->planar ? a->planar : pp.path[0] ? pp.path : "built-in defaults");
		for (int i = 0; i < FIT_N; i++)
			printf("  %s = %.3g\n", fit_name[i], *fit_param(&pp, i));
	}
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
