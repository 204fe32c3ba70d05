/* The references the diagnosis compares with, found and loaded one way for gearwatchd and
 * `gearwatch diagnose`, so that the two cannot drift apart.
 *
 * Baseline: the override when given, else [baseline] path; a file without a "format" member
 * (a plain feature file, which the threshold rules read) is no learned baseline: the
 * diagnosis then compares with the model, and note says so. Signatures: the override when
 * given, else [signatures] path, else signatures.json beside the configuration file when it
 * exists (gw_config_signatures_path). With neither, the diagnosis is off. */
#ifndef GW_DIAGREF_H
#define GW_DIAGREF_H

#include "base/err.h"
#include "conf/config.h"
#include "diag/baseline.h"
#include "diag/signature.h"

struct gw_diagref {
	struct gw_baseline *base;       /* NULL: none (or a plain feature file) */
	struct gw_signatures *sig;      /* NULL: none */
	char baseline_path[4200];       /* the file read, "" when none */
	char signatures_path[4200];
	char note[GW_ERR_MAX];          /* "" or why a baseline file was not used */
};

/* baseline, signatures: overrides, NULL for the configuration's. 0, or a negative errno
 * with err naming the file (out is then empty). */
int gw_diagref_load(const struct gw_config *cfg, const char *baseline, const char *signatures,
		    struct gw_diagref *out, char err[GW_ERR_MAX]);
void gw_diagref_free(struct gw_diagref *r);

#endif
