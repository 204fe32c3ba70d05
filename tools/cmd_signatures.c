/* gearwatch signatures: reference fault signatures from the model. */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "diag/dfeat.h"
#include "diag/signature.h"
#include "planar.h"
#include "simrun.h"

static const char usage_text[] =
	"usage: gearwatch signatures [--config FILE] -o OUT.json [--rpm LIST] [--load LIST]\n"
	"                            [--spall LIST] [--crack LIST] [--combined LIST]\n"
	"                            [--rate HZ] [--blocks N] [--noise G]\n\n"
	"Run the model for the healthy gearbox, a planet-1 spall, a sun crack and both at once,\n"
	"over a grid of severities (1 = the seed's defect) and operating points, analyse every run\n"
	"with the daemon's streaming analysis in blocks that put every fault line on a bin (48\n"
	"carrier revolutions for the rig, whatever [analysis] block_carrier_revs says) and write\n"
	"each run's lines (every sideband family, envelope fault lines; power re TSA RMS, mean\n"
	"over sensors and blocks) and their excess power over the healthy run at the same\n"
	"operating point. The file serves an analysis of any block length.\n"
	"Lists are comma separated. Runs last the warm-up plus N analysis blocks at that speed.\n\n"
	"  -c, --config FILE   configuration (gearbox, sensors, tacho, [model], [structure],\n"
	"                      [analysis])\n"
	"  -o, --output FILE   the signature file (required)\n"
	"  -r, --rpm LIST      input speeds, rpm (default 500,890,1000)\n"
	"  -l, --load LIST     load torques, N m (default: [model] load_nm)\n"
	"  -s, --spall LIST    planet spall severities (default 0.25,0.5,1)\n"
	"  -k, --crack LIST    sun crack severities (default 0.25,0.5,1)\n"
	"  -b, --combined LIST severities of both at once, same for each (default 0.5,1)\n"
	"      --rate HZ       simulated sample rate (default 4096)\n"
	"      --blocks N      analysis blocks per run (default 1)\n"
	"      --noise G       RMS sensor noise, g (default 0.002)\n"
	"  -h, --help          this text\n";

#define MAX_LIST 16

struct list {
	size_t n;
	double v[MAX_LIST];
};

static int parse_list(const char *s, struct list *l)
{
	char buf[512], *save = NULL;

	snprintf(buf, sizeof buf, "%s", s);
	l->n = 0;
	for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
		if (l->n >= MAX_LIST || gw_cli_parse_double(t, &l->v[l->n]) < 0 || l->v[l->n] < 0)
			return -EINVAL;
		l->n++;
	}
	return l->n ? 0 : -EINVAL;
}

struct collect {
	struct gw_sig_block *v;
	size_t n, max;
	int err;
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct collect *c = user;

	/* the first block holds the model's start-up transient */
	if (r->block == 0 || c->n >= c->max)
		return;
	gw_sig_block_from_result(r, &c->v[c->n++]);
}

/* pp: the planar model's parameters when [model] kind is planar, else NULL */
static int one_run(const struct gw_config *cfg, const struct gw_planar_params *pp,
		   struct gw_signatures *sig, enum gw_sig_cond cond, double spall, double crack,
		   double rpm, double load, double rate, int blocks, double noise)
{
	const double carrier_hz = rpm / 60 * cfg->gearbox.zs / (cfg->gearbox.zs + cfg->gearbox.zr);
	char prof[64], err[GW_ERR_MAX];
	struct collect c = { .max = (size_t)blocks };
	struct gw_simrun_opts o = {
		.condition = gw_sig_cond_name(cond), .spall_severity = spall, .crack_severity = crack,
		.load_nm = load, .profile = prof, .rate_hz = rate, .noise_g = noise, .seed = 7,
		.on_result = on_result, .user = &c, .model = cfg->model.kind, .planar = pp,
	};
	int r;

	snprintf(prof, sizeof prof, "steady:%g", rpm);
	o.seconds = (blocks + 1) * cfg->analysis.block_carrier_revs / carrier_hz + 1;
	c.v = calloc((size_t)blocks, sizeof *c.v);
	if (!c.v)
		return -ENOMEM;
	r = gw_simrun(cfg, &o, err);
	if (r < 0)
		fprintf(stderr, "gearwatch signatures: %s at %g rpm: %s\n", o.condition, rpm, err);
	else if (c.n == 0) {
		fprintf(stderr, "gearwatch signatures: %s at %g rpm gave no analysis block\n",
			o.condition, rpm);
		r = -ENODATA;
	} else {
		r = gw_sig_add_run(sig, cond, spall, crack, rpm, load, c.v, c.n);
		if (r < 0)
			fprintf(stderr, "gearwatch signatures: out of memory\n");
	}
	free(c.v);
	return r;
}

struct signatures_args {
	const char *config, *output;
	struct list rpm, load, spall, crack, both;
	double rate, blocks_d, noise;
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct signatures_args *a)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' }, { "output", required_argument, NULL, 'o' },
		{ "rpm", required_argument, NULL, 'r' }, { "load", required_argument, NULL, 'l' },
		{ "spall", required_argument, NULL, 's' }, { "crack", required_argument, NULL, 'k' },
		{ "combined", required_argument, NULL, 'b' }, { "rate", required_argument, NULL, 'R' },
		{ "blocks", required_argument, NULL, 'B' }, { "noise", required_argument, NULL, 'N' },
		{ "help", no_argument, NULL, 'h' }, { NULL, 0, NULL, 0 },
	};
	int c;

	optind = 1;
	while ((c = gw_cli_getopt(argc, argv, "c:o:r:l:s:k:b:h", opts)) != -1) {
		struct list *l = NULL;
		double *d = NULL;

		switch (c) {
		case 'c': a->config = optarg; continue;
		case 'o': a->output = optarg; continue;
		case 'r': l = &a->rpm; break;
		case 'l': l = &a->load; break;
		case 's': l = &a->spall; break;
		case 'k': l = &a->crack; break;
		case 'b': l = &a->both; break;
		case 'R': d = &a->rate; break;
		case 'B': d = &a->blocks_d; break;
		case 'N': d = &a->noise; break;
		case 'h': fputs(usage_text, stdout); return GW_EXIT_OK;
		default: return GW_EXIT_USAGE;
		}
		if (l && parse_list(optarg, l) < 0)
			return gw_cli_usage_error("--%s: expected up to %d comma-separated "
						  "numbers >= 0, got '%s'",
						  opts[c == 'r' ? 2 : c == 'l' ? 3 : c == 's' ? 4 :
						       c == 'k' ? 5 : 6].name, MAX_LIST, optarg);
		if (d && (gw_cli_parse_double(optarg, d) < 0 || !(*d > 0) ||
			  (d == &a->blocks_d && (*d != floor(*d) || *d > 100))))
			return gw_cli_usage_error("expected a positive number%s, got '%s'",
						  d == &a->blocks_d ? " (whole, <= 100)" : "", optarg);
	}
	if (optind != argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	if (!a->output)
		return gw_cli_usage_error("-o OUT.json is required");
	return -1;
}

static int run(const struct signatures_args *a)
{
	struct gw_config cfg;
	struct gw_signatures *sig = NULL;
	struct list load = a->load;
	const struct list *rpm = &a->rpm, *spall = &a->spall, *crack = &a->crack, *both = &a->both;
	const double rate = a->rate, blocks_d = a->blocks_d, noise = a->noise;
	struct gw_planar_params pp;
	const struct gw_planar_params *ppp = NULL;
	char err[GW_ERR_MAX];
	int status = gw_cli_load_config(a->config, &cfg);

	if (status)
		return status;
	if (cfg.model.kind == GW_MODEL_PLANAR) {
		if (gw_planar_params_for(cfg.path, NULL, &pp, err) < 0) {
			fprintf(stderr, "gearwatch signatures: %s\n", err);
			return GW_EXIT_FAILURE;
		}
		ppp = &pp;
	}
	if (!load.n) {
		load.n = 1;
		load.v[0] = cfg.model.load_nm;
	}
	/* every line on a bin, read without leakage: the signature holds the lines themselves,
	 * whatever block length the analysis that uses it is configured with */
	cfg.analysis.block_carrier_revs = gw_sig_resolution_revs(&cfg.gearbox);
	cfg.analysis.block_hop_carrier_revs = 0;
	status = GW_EXIT_FAILURE;
	if (gw_sig_new(&cfg.gearbox, &sig) < 0)
		goto cleanup;
	sig->made_with = json_pack("{s:s, s:s, s:f, s:f, s:i, s:f, s:i}", "config", cfg.path,
				   "model", gw_model_kind_name(cfg.model.kind), "rate_hz", rate,
				   "noise_g", noise, "blocks_per_run", (int)blocks_d,
				   "block_carrier_revs", cfg.analysis.block_carrier_revs, "seed", 7);
	for (size_t li = 0; li < load.n; li++)
		for (size_t ri = 0; ri < rpm->n; ri++) {
			const double rp = rpm->v[ri], ld = load.v[li];
			const int nb = (int)blocks_d;

			if (one_run(&cfg, ppp, sig, GW_SIG_HEALTHY, 0, 0, rp, ld, rate, nb, noise) < 0)
				goto cleanup;
			for (size_t i = 0; i < spall->n; i++)
				if (one_run(&cfg, ppp, sig, GW_SIG_SPALL, spall->v[i], 0, rp, ld, rate, nb,
					    noise) < 0)
					goto cleanup;
			for (size_t i = 0; i < crack->n; i++)
				if (one_run(&cfg, ppp, sig, GW_SIG_CRACK, 0, crack->v[i], rp, ld, rate, nb,
					    noise) < 0)
					goto cleanup;
			for (size_t i = 0; i < both->n; i++)
				if (one_run(&cfg, ppp, sig, GW_SIG_COMBINED, both->v[i], both->v[i], rp, ld, rate,
					    nb, noise) < 0)
					goto cleanup;
		}
	if (gw_sig_finish(sig) < 0) {
		fprintf(stderr, "gearwatch signatures: a fault run has no healthy run at its speed\n");
		goto cleanup;
	}
	if (gw_sig_save(sig, a->output, err) < 0) {
		fprintf(stderr, "gearwatch signatures: %s\n", err);
		goto cleanup;
	}
	status = GW_EXIT_OK;
cleanup:
	gw_sig_free(sig);
	return status;
}

int gw_cmd_signatures(int argc, char **argv)
{
	struct signatures_args a = {
		.rpm = { 3, { 500, 890, 1000 } }, .load = { 0, { 0 } },
		.spall = { 3, { 0.25, 0.5, 1 } }, .crack = { 3, { 0.25, 0.5, 1 } },
		.both = { 2, { 0.5, 1 } }, .rate = 4096, .blocks_d = 1, .noise = 0.002,
	};
	const int st = parse_args(argc, argv, &a);

	return st >= 0 ? st : run(&a);
}
