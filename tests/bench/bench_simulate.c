/* Simulation speed: 10 s of 51.2 kHz output of the shipped rig (etc/gearwatch.conf), one
 * core, in simulated seconds per CPU second, for the torsional model (the default; issue 3's
 * target >= 20) and the planar one (--model planar, etc/model-planar.conf; issue 13's target
 * >= 100). A figure, never an assertion. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "conf/config.h"
#include "model.h"
#include "planar.h"
#include "profile.h"

static double cpu_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static struct gw_planar_params planar_params;

static int run(const struct gw_config *cfg, const char *spec, enum gw_condition c,
	       enum gw_model_kind kind)
{
	const double rate = 51200, duration = 10;
	const size_t block = 8192;
	char err[GW_ERR_MAX];
	struct gw_profile *p;
	struct gw_model *m;
	struct gw_sim_opts o;

	if (gw_profile_parse(spec, &p, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return 1;
	}
	gw_sim_opts_default(&o);
	o.profile = p;
	o.condition = c;
	o.rate_hz = rate;
	o.model = kind;
	o.planar = &planar_params;
	const double t0 = cpu_s();

	if (gw_model_new(cfg, &o, &m, err) < 0) {
		fprintf(stderr, "%s\n", err);
		gw_profile_free(p);
		return 1;
	}
	float *buf = malloc(block * gw_model_channels(m) * sizeof *buf);
	size_t left = (size_t)(rate * duration);

	while (buf && left) {
		const size_t n = left < block ? left : block;

		if (gw_model_run(m, buf, n) < 0)
			break;
		left -= n;
	}
	const double used = cpu_s() - t0;

	const struct gw_planar *pl = gw_model_planar(m);

	printf("bench_simulate: %-9s %zu accel. %-8s %-14s %4.0f s at %5.0f Hz (%s %d, dt %.3g us, "
	       "%zu matrices): %.2f s CPU, %.1f simulated s per CPU s\n", gw_model_kind_name(kind),
	       cfg->n_sensors,
	       gw_condition_name(c), spec, duration, rate,
	       pl ? "outputs per step" : "sub-steps", pl ? gw_planar_ratio(pl) : gw_model_substeps(m),
	       gw_model_step_s(m) * 1e6, gw_model_factorisations(m), used, duration / used);
	free(buf);
	gw_model_free(m);
	gw_profile_free(p);
	return left ? 1 : 0;
}

int main(void)
{
	struct gw_config cfg;
	char err[GW_ERR_MAX];

	if (gw_config_load("etc/gearwatch.conf", &cfg, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return 1;
	}
	if (gw_planar_params_for(cfg.path, NULL, &planar_params, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return 1;
	}
	int r = 0;

	for (int k = 0; k < 2; k++) {
		const enum gw_model_kind kind = k ? GW_MODEL_PLANAR : GW_MODEL_TORSIONAL;

		r |= run(&cfg, "steady:890", GW_COND_HEALTHY, kind) |
		     run(&cfg, "steady:890", GW_COND_COMBINED, kind) |
		     run(&cfg, "ramp:0:1000:10", GW_COND_COMBINED, kind);
	}
	/* issue 13's case: one accelerometer (the others' channels stay silent) */
	cfg.n_sensors = 1;
	r |= run(&cfg, "steady:890", GW_COND_COMBINED, GW_MODEL_PLANAR);
	return r;
}
