/* A recording (any file libsndfile reads, volts) and its sidecar, run through the streaming
 * analysis: shared by the baseline and diagnose commands. */
#ifndef GW_RECORDING_H
#define GW_RECORDING_H

#include "analysis.h"
#include "config.h"

/* cfg is copied and updated from the sidecar beside file when there is one; the effective
 * configuration is passed to on_result's user through *effective (may be NULL). 0, or 1
 * with the message printed as "prog: ...". */
int gw_recording_analyze(const char *prog, const char *file, const struct gw_config *cfg,
			 struct gw_config *effective,
			 void (*on_result)(const struct gw_analysis_result *r, void *user),
			 void *user, size_t *blocks);

#endif
