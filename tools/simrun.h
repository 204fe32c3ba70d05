/* One simulated run of the model (model/model.h) fed, in process, through the streaming
 * analysis the daemon runs (common/dsp/analysis.h): for signatures and evaluation tools. */
#ifndef GW_SIMRUN_H
#define GW_SIMRUN_H

#include <stdint.h>

#include "conf/config.h"
#include "dsp/analysis.h"
#include "model.h"

struct gw_simrun_opts {
	const char *condition;      /* "healthy", "spall", "crack", "combined" */
	double spall_severity, crack_severity;
	double load_nm;             /* NAN: [model] load_nm */
	const char *profile;        /* "steady:890", "ramp:0:1000:30", "csv:FILE" */
	double seconds;
	double rate_hz;
	double noise_g;
	uint64_t seed;
	double block_carrier_revs;  /* 0: [analysis] */
	void (*on_result)(const struct gw_analysis_result *r, void *user);
	void *user;
	/* the model to run (zero: the torsional), the planar one's parameters (NULL: built-in) */
	enum gw_model_kind model;
	const struct gw_planar_params *planar;
	/* optional: every simulated chunk, interleaved volts (for writers) */
	int (*on_frames)(const float *frames, size_t n, size_t channels, void *user);
};

/* 0, or a negative errno with err set. */
int gw_simrun(const struct gw_config *cfg, const struct gw_simrun_opts *o,
	      char err[GW_ERR_MAX]);

#endif
