/* The learned healthy baseline, speed-aware and per block length: for every diagnostic
 * feature (dfeat.h, lines in the order domain, dB re TSA RMS) its centre (median) and robust
 * spread (1.4826 x median absolute deviation, the standard deviation for Gaussian data) per
 * speed bin of bin_rpm (bin k holds input speeds [k bin_rpm, (k + 1) bin_rpm)) and per block
 * length (the block's carrier revolutions, gw_dvec bins_per_order), because a line's level
 * changes with speed, and a line near the noise floor reads higher and scatters more in a
 * shorter block (the floor's power in one order bin grows as the bin widens, 1/revolutions):
 * the 8-revolution blocks of a run-up are never compared with what 48-revolution steady
 * blocks read at the same speed. And per kind of speed within the block: steady, or varying
 * (rpm_max - rpm_min over GW_BASELINE_VARYING of the mean: a fluctuating speed, a sweep),
 * because a line beside a resonance reads higher when the speed swings it across the peak
 * than when it stays beside it. The same over all speeds and lengths is kept for
 * information only.
 *
 * Learning (gw_baseline_learner_add) takes steady, fluctuating and sweep (run-up,
 * coast-down) blocks alike. A block is learned in the bin of its mean speed and its length
 * when its speed range (rpm_max - rpm_min) is at most one bin width: its speeds then lie
 * within one bin width of that bin's centre, no farther than a steady block at the bin's
 * edge is from the centre's level. A wider block (a fast sweep with long blocks) averages
 * lines over speeds the bin does not hold: it is skipped and counted, never put in a bin.
 *
 * A bin is learned when it has at least GW_BASELINE_MIN_BLOCKS blocks. The reference at a
 * speed, length and kind (gw_baseline_ref_at) is the bin holding them when it is learned (a
 * steady block whose steady bin is not learned takes the varying one of its speed and length
 * when that is: its spread is the wider; a varying block never takes a steady bin); when the
 * speed lies between that bin's centre and the centre of a learned neighbour of the same
 * length and kind, the centre is interpolated linearly in rpm between the two and the spread is the
 * larger of the two (an amplitude that changes with speed is followed, the spread is never
 * narrowed). A speed and length whose own bin is not learned has no reference: "not learned
 * at this speed" (never the nearest bin, never another length, never the all-speeds figures).
 *
 * File (JSON, written by `gearwatch baseline learn` and `gearwatch ctl learn-baseline`,
 * loaded from [baseline] path):
 *   { "format": "gearwatch-baseline", "version": 5,
 *     "gearbox": { "sun_teeth": 16, ... },
 *     "bin_rpm": 100, "min_blocks": 3, "blocks": 42, "skipped_blocks": 3,
 *     "features": { "ring_a.rms": 0.81, ... },        medians of the analysis's named
 *                                                      features over all speeds (what
 *                                                      daemon/featref.c and over_baseline
 *                                                      alarms read)
 *     "names": [ "ring_a.planet.m1k-3", ... ],
 *     "all":  { "blocks": 42, "median": [ ... ], "spread": [ ... ] },
 *     "bins": [ { "rpm_lo": 800, "rpm_hi": 900, "carrier_revs": 48, "speed_varies": false,
 *                 "blocks": 30, "median": [...], "spread": [...] }, ... ] }
 * median and spread are in dB, aligned with names; null where a feature had no value. Every
 * bin with a block is listed, learned or not, by speed, then length, then steady before
 * varying. Version 5; older files are refused with how to learn them again (version 4 put
 * steady and varying blocks of one length in one bin; version 3 blocks of every length;
 * versions 1 and 2 merged the planet lines j = -1, 0, +1 of one sideband). */
#ifndef GW_BASELINE_H
#define GW_BASELINE_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "base/err.h"
#include "diag/dfeat.h"
#include "dsp/analysis.h"
#include "dsp/kinematics.h"

#define GW_BASELINE_MIN_BLOCKS 3
/* A block's speed varies when its range exceeds this fraction of its mean: steady running
 * holds a few 0.01 %, the evaluation's +/- 3 % fluctuation and every sweep block exceed it. */
#define GW_BASELINE_VARYING 0.01

/* rpm_max - rpm_min > GW_BASELINE_VARYING rpm_mean */
bool gw_baseline_speed_varies(double rpm_min, double rpm_max, double rpm_mean);

struct gw_baseline;
struct gw_baseline_learner;

/* What a bin holds (learner and baseline alike). */
struct gw_baseline_bin_info {
	double rpm_lo, rpm_hi;
	double carrier_revs;   /* block length; 0: not known (a vector without bins_per_order) */
	bool varying;          /* of blocks whose speed varies (gw_baseline_speed_varies) */
	size_t blocks;
	bool learned;          /* blocks >= GW_BASELINE_MIN_BLOCKS */
};

int gw_baseline_learner_new(const struct gw_gearbox *g, double bin_rpm,
			   struct gw_baseline_learner **out);
void gw_baseline_learner_free(struct gw_baseline_learner *l);
/* One healthy block: its diagnostic features and (optional) the analysis's named features.
 * 0 when learned, GW_BASELINE_SKIPPED when its speed range is wider than a bin (or its
 * speed is not a number >= 0): counted, nothing learned. Allocates; -ENOMEM. */
#define GW_BASELINE_SKIPPED 1
int gw_baseline_learner_add(struct gw_baseline_learner *l, const struct gw_dvec *v,
			   const struct gw_feature *named, size_t n_named);
size_t gw_baseline_learner_blocks(const struct gw_baseline_learner *l);   /* learned */
size_t gw_baseline_learner_skipped(const struct gw_baseline_learner *l);
/* The bins with a block so far, by speed and then length: at most max into out; returns how
 * many there are. */
size_t gw_baseline_learner_bins(const struct gw_baseline_learner *l,
				struct gw_baseline_bin_info *out, size_t max);
/* -ENODATA with no block learned. */
int gw_baseline_learner_finish(const struct gw_baseline_learner *l, struct gw_baseline **out);

/* -EINVAL with err "PATH: ..." for bad JSON, another format or version, another gearbox;
 * -ENOMSG for JSON without a "format" member (a plain feature file for threshold alarms). */
int gw_baseline_load(const char *path, const struct gw_gearbox *g, struct gw_baseline **out,
		    char err[GW_ERR_MAX]);
int gw_baseline_save(const struct gw_baseline *h, const char *path, char err[GW_ERR_MAX]);
void gw_baseline_free(struct gw_baseline *h);

size_t gw_baseline_blocks(const struct gw_baseline *h);
size_t gw_baseline_skipped(const struct gw_baseline *h);
double gw_baseline_bin_rpm(const struct gw_baseline *h);
/* The file version it was read from (1: sweep blocks binned by mean speed whatever their
 * range), the current one when learned. */
int gw_baseline_version(const struct gw_baseline *h);
/* Its bins, by speed and then length, as gw_baseline_learner_bins. */
size_t gw_baseline_bins(const struct gw_baseline *h, struct gw_baseline_bin_info *out,
			size_t max);

/* [ { "rpm_lo": 500, "rpm_hi": 600, "carrier_revs": 48, "speed_varies": false, "blocks": 4,
 *     "learned": true }, ... ]:
 * new reference, NULL on no memory. */
json_t *gw_baseline_bins_json(const struct gw_baseline_bin_info *bins, size_t n);
/* "500-600 rpm 48 revs 4 blocks, 600-700 rpm 8 revs varying 1 block (not learned), ..." into
 * buf (truncated; no "revs" for a length that is not known). */
void gw_baseline_bins_text(const struct gw_baseline_bin_info *bins, size_t n, char *buf,
			   size_t size);

/* The learned speeds, contiguous bins of one length and kind merged, the longest blocks first
 * and steady before varying: "500-700, 800-900 rpm at 48 revs; 800-900 rpm at 48 revs varying;
 * 300-1000 rpm at 8 revs varying", or "no speed". */
void gw_baseline_learned_text(const struct gw_baseline *h, char *buf, size_t size);

/* The reference at one speed: one learned bin, or two neighbours and a weight. */
struct gw_baseline_ref {
	bool learned;
	size_t own;            /* bin index of the speed's own bin */
	size_t lo, hi;         /* bin indices, one of them own (lo == hi: own alone) */
	double w_hi;           /* weight of bin hi in the centre, 0..1 */
	struct gw_baseline_bin_info bin;   /* the bin holding the speed (learned or not) */
};

/* The reference at rpm for blocks of carrier_revs whose speed varies or not (the rule at the
 * top). ref->learned false: not learned at this speed, length and kind, ref->bin says which
 * bin and how many blocks it has (blocks 0 and rpm_lo/hi of the bin the speed would fall in
 * when it has none). */
void gw_baseline_ref_at(const struct gw_baseline *h, double rpm, double carrier_revs,
			bool varying, struct gw_baseline_ref *ref);

/* Centre and spread (dB) of feature name by ref (learned); 0, or -ENOENT when the baseline
 * has no such feature or the bin(s) had no value of it. */
int gw_baseline_ref_lookup(const struct gw_baseline *h, const struct gw_baseline_ref *ref,
			   const char *name, double *centre_db, double *spread_db);

/* Both at once: 0, -ENOENT as above, or -ERANGE when rpm is not learned at that length. */
int gw_baseline_lookup(const struct gw_baseline *h, const char *name, double rpm,
		      double carrier_revs, bool varying, double *centre_db, double *spread_db);

/* Median and spread of xs[n] (reorders xs). */
void gw_baseline_median_mad(double *xs, size_t n, double *median, double *spread);

#endif
