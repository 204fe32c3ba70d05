/* Reference fault signatures from the model (docs/theory.md §6): for each condition (healthy,
 * planet spall, sun crack, both), severity and operating point, the diagnostic features
 * (dfeat.h, averaged over the sensors and the analysis blocks of one simulated run) and
 * their change from the healthy run at the same operating point, in dB.
 *
 * File (JSON, written by `gearwatch signatures`, loaded from [signatures] path):
 *   { "format": "gearwatch-signatures", "version": 1,
 *     "gearbox": { "sun_teeth": 16, ... },
 *     "made_with": { "rate_hz": 8192, "seconds": 20, "block_carrier_revs": 48, ... },
 *     "keys": [ "planet.m1k-3", "env.sun1", ... ],
 *     "orders": [ 56.875, ... ],                     carrier orders, aligned with keys
 *     "runs": [ { "condition": "spall", "spall_severity": 0.5, "crack_severity": 0,
 *                 "rpm": 890, "load_nm": 600, "blocks": 2,
 *                 "db": [ ... ], "delta_db": [ ... ] }, ... ] }
 * db and delta_db are aligned with keys; null where a run had no value. */
#ifndef GW_SIGNATURE_H
#define GW_SIGNATURE_H

#include <jansson.h>
#include <stddef.h>

#include "base/err.h"
#include "diag/dfeat.h"
#include "dsp/kinematics.h"

enum gw_sig_cond { GW_SIG_HEALTHY, GW_SIG_SPALL, GW_SIG_CRACK, GW_SIG_COMBINED,
		   GW_SIG_COND_COUNT };
const char *gw_sig_cond_name(enum gw_sig_cond c); /* "healthy", "spall", "crack", "combined" */

struct gw_sig_run {
	enum gw_sig_cond cond;
	double spall_severity, crack_severity;
	double rpm, load_nm;
	size_t blocks;
	double *db, *delta_db;   /* n_keys each, NAN where missing */
};

struct gw_signatures {
	struct gw_gearbox gb;
	size_t n_keys;
	char **keys;
	double *orders;
	size_t n_runs;
	struct gw_sig_run *runs;
	json_t *made_with;
};

/* An empty set for gearbox g; -ENOMEM. */
int gw_sig_new(const struct gw_gearbox *g, struct gw_signatures **out);
void gw_sig_free(struct gw_signatures *s);

/* Add one run from the dvecs of its blocks (mean over blocks and sensors per key). */
int gw_sig_add_run(struct gw_signatures *s, enum gw_sig_cond cond, double spall_severity,
		   double crack_severity, double rpm, double load_nm, const struct gw_dvec *blocks,
		   size_t n_blocks);

/* delta_db of every run against the healthy run of the same rpm and load (-ENOENT when a
 * fault run has no healthy partner). */
int gw_sig_finish(struct gw_signatures *s);

int gw_sig_save(const struct gw_signatures *s, const char *path, char err[GW_ERR_MAX]);
/* -EINVAL with err "PATH: ..." (bad JSON, format, version, another gearbox). */
int gw_sig_load(const char *path, const struct gw_gearbox *g, struct gw_signatures **out,
		char err[GW_ERR_MAX]);

int gw_sig_key_index(const struct gw_signatures *s, const char *key); /* or -1 */

/* The grid rpm nearest to rpm (among runs of the load nearest to load_nm; NAN: the most
 * common load), and that load. -ENOENT when there is no run. */
int gw_sig_nearest_op(const struct gw_signatures *s, double rpm, double load_nm,
		      double *op_rpm, double *op_load_nm);

/* Runs of condition cond at exactly (op_rpm, op_load_nm), by increasing severity (for
 * combined: spall severity); returns how many (<= max). */
size_t gw_sig_runs_at(const struct gw_signatures *s, enum gw_sig_cond cond, double op_rpm,
		      double op_load_nm, const struct gw_sig_run **out, size_t max);

#endif
