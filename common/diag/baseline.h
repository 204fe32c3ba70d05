/* The learned healthy baseline: for every diagnostic feature (dfeat.h) its centre (median)
 * and robust spread (1.4826 x median absolute deviation, the standard deviation for
 * Gaussian data) in speed bins of bin_rpm, plus the same over all speeds.
 *
 * File (JSON, written by `gearwatch baseline learn`, loaded from [baseline] path):
 *   { "format": "gearwatch-baseline", "version": 1,
 *     "gearbox": { "sun_teeth": 16, ... },
 *     "bin_rpm": 100, "blocks": 42,
 *     "features": { "ring_a.rms": 0.81, ... },        medians of the analysis's named
 *                                                      features (what daemon/featref.c and
 *                                                      over_baseline alarms read)
 *     "names": [ "ring_a.planet.m1k-3", ... ],
 *     "all":  { "blocks": 42, "median": [ ... ], "spread": [ ... ] },
 *     "bins": [ { "rpm_lo": 800, "rpm_hi": 900, "blocks": 30, "median": [...],
 *                 "spread": [...] }, ... ] }
 * median and spread are in dB, aligned with names; null where a feature had no value.
 * Lookup takes the bin holding the speed when it has at least GW_BASELINE_MIN_BLOCKS blocks,
 * else the nearest such bin within two bin widths, else "all". */
#ifndef GW_BASELINE_H
#define GW_BASELINE_H

#include <stddef.h>

#include "base/err.h"
#include "diag/dfeat.h"
#include "dsp/analysis.h"
#include "dsp/kinematics.h"

#define GW_BASELINE_MIN_BLOCKS 3

struct gw_baseline;
struct gw_baseline_learner;

int gw_baseline_learner_new(const struct gw_gearbox *g, double bin_rpm,
			   struct gw_baseline_learner **out);
void gw_baseline_learner_free(struct gw_baseline_learner *l);
/* One healthy block: its diagnostic features and (optional) the analysis's named features.
 * Allocates; -ENOMEM. */
int gw_baseline_learner_add(struct gw_baseline_learner *l, const struct gw_dvec *v,
			   const struct gw_feature *named, size_t n_named);
size_t gw_baseline_learner_blocks(const struct gw_baseline_learner *l);
/* -ENODATA with no block. */
int gw_baseline_learner_finish(const struct gw_baseline_learner *l, struct gw_baseline **out);

/* -EINVAL with err "PATH: ..." for bad JSON, another format or version, another gearbox;
 * -ENOMSG for JSON without a "format" member (a plain feature file for threshold alarms). */
int gw_baseline_load(const char *path, const struct gw_gearbox *g, struct gw_baseline **out,
		    char err[GW_ERR_MAX]);
int gw_baseline_save(const struct gw_baseline *h, const char *path, char err[GW_ERR_MAX]);
void gw_baseline_free(struct gw_baseline *h);

size_t gw_baseline_blocks(const struct gw_baseline *h);

/* Centre and spread (dB) of feature name at rpm; 0, or -ENOENT. */
int gw_baseline_lookup(const struct gw_baseline *h, const char *name, double rpm,
		      double *centre_db, double *spread_db);

/* Median and spread of xs[n] (reorders xs). */
void gw_baseline_median_mad(double *xs, size_t n, double *median, double *spread);

#endif
