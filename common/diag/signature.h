/* Reference fault signatures from the model (docs/theory.md §6), per line and independent of
 * the analysis block length: for each condition (healthy, planet spall, sun crack, both),
 * severity and operating point, every line the analysis reads (the sideband lines of all
 * four families, shared or not, the envelope at the fault orders, and every other bin of the
 * order spectrum that stands GW_SIG_BIN_OVER_NOISE_DB above the noise, keyed
 * "o<bin>": lines the families do not list still leak into their readings; mean power over
 * the sensors and blocks of one simulated run, re the TSA RMS squared) and its excess power
 * over the healthy run at the same operating point. The runs are analysed with blocks of a
 * whole multiple of gw_sig_resolution_revs carrier revolutions, so that every line of every
 * family falls on a bin and is read without leakage: a resolved line's power does not
 * depend on the block length (noise per bin does, and the excess of a line over the
 * healthy gearbox is free of it: the runs share their noise). What an analysis of another
 * block length reads at a line's order — the line itself plus what its neighbours leak into
 * that reading — is predicted from these lines with gw_sig_weight.
 *
 * File (JSON, written by `gearwatch signatures`, loaded from [signatures] path):
 *   { "format": "gearwatch-signatures", "version": 2,
 *     "gearbox": { "sun_teeth": 16, ... },
 *     "made_with": { "rate_hz": 4096, "block_carrier_revs": 48, ... },
 *     "keys": [ "planet.m1k-3j-1", "pp.m1k-1j-2", "env.sun1", ... ],
 *     "orders": [ 56.875, ... ],                     carrier orders, aligned with keys
 *     "runs": [ { "condition": "healthy", ..., "level_db": [ ... ] },
 *               { "condition": "spall", "spall_severity": 0.5, "crack_severity": 0,
 *                 "rpm": 890, "load_nm": 600, "blocks": 2, "excess_db": [ ... ] }, ... ] }
 * level_db (healthy runs): 10 log10 of the line's mean power re TSA RMS^2, null where the
 * run has no value; excess_db (fault runs): 10 log10 of its power minus the healthy run's at
 * the same operating point where the fault at least doubles it, else null. 0.01 dB. Version 1 files (dB per key re the TSA RMS, valid only for the block
 * length they were made with) are refused with how to make them again. */
#ifndef GW_SIGNATURE_H
#define GW_SIGNATURE_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "base/err.h"
#include "diag/dfeat.h"
#include "dsp/analysis.h"
#include "dsp/kinematics.h"

#define GW_SIG_VERSION 2
#define GW_SIG_KEY_MAX 32
#define GW_SIG_BLOCK_MAX 32768
/* a spectral bin of the signature's analysis is kept as a line when its power stands this
 * far above the noise (the lowest tenth of the block's bins), dB */
#define GW_SIG_BIN_OVER_NOISE_DB 3

enum gw_sig_cond { GW_SIG_HEALTHY, GW_SIG_SPALL, GW_SIG_CRACK, GW_SIG_COMBINED,
		   GW_SIG_COND_COUNT };
const char *gw_sig_cond_name(enum gw_sig_cond c); /* "healthy", "spall", "crack", "combined" */

/* The lines of one analysis block, mean power over its sensors with a TSA. */
struct gw_sig_block {
	size_t n;
	struct {
		char key[GW_SIG_KEY_MAX];
		double order;      /* carrier orders */
		double pow;        /* power re TSA RMS^2 */
	} line[GW_SIG_BLOCK_MAX];
};

void gw_sig_block_from_result(const struct gw_analysis_result *r, struct gw_sig_block *out);

struct gw_sig_run {
	enum gw_sig_cond cond;
	double spall_severity, crack_severity;
	double rpm, load_nm;
	size_t blocks;
	double *pow;             /* n_keys: mean power re TSA RMS^2, NAN where missing */
	double *excess;          /* n_keys: pow - the healthy run's, >= 0 (0 where not above) */
};

struct gw_signatures {
	struct gw_gearbox gb;
	size_t n_keys;
	char **keys;
	double *orders;
	bool *envelope;          /* key "env.*": an envelope line */
	bool *named;             /* a family or envelope line (not "o<bin>"): a diagnostic key */
	size_t n_runs;
	struct gw_sig_run *runs;
	json_t *made_with;
	double block_revs;       /* made_with.block_carrier_revs: the resolution of its lines */
	size_t hcap;             /* the keys' hash table (gw_sig_key_index): hcap slots */
	int *htab;
};

/* Carrier revolutions in which every sun, planet and ring fault line of gearbox g completes
 * whole cycles: lcm of Zs / gcd(Zr, Zs) and Zp / gcd(Zr, Zp), raised to a multiple >= 16
 * (48 for the rig). Blocks of a multiple of it read every line on its bin. */
int gw_sig_resolution_revs(const struct gw_gearbox *g);

/* An empty set for gearbox g; -ENOMEM. */
int gw_sig_new(const struct gw_gearbox *g, struct gw_signatures **out);
void gw_sig_free(struct gw_signatures *s);

/* Add one run from its blocks (mean power over blocks per key). */
int gw_sig_add_run(struct gw_signatures *s, enum gw_sig_cond cond, double spall_severity,
		   double crack_severity, double rpm, double load_nm,
		   const struct gw_sig_block *blocks, size_t n_blocks);

/* excess of every run against the healthy run of the same rpm and load (-ENOENT when a
 * fault run has no healthy partner). */
int gw_sig_finish(struct gw_signatures *s);

int gw_sig_save(const struct gw_signatures *s, const char *path, char err[GW_ERR_MAX]);
/* -EINVAL with err "PATH: ..." (bad JSON, format, an old version with how to make the file
 * again, another gearbox). */
int gw_sig_load(const char *path, const struct gw_gearbox *g, struct gw_signatures **out,
		char err[GW_ERR_MAX]);

int gw_sig_key_index(const struct gw_signatures *s, const char *key); /* or -1 */

/* What an analysis with bins_per_order bins per carrier order reads at line `key` as a power
 * ratio: w[j] weighs line j's power (w[key] = 1; 0 for lines that cannot reach the reading).
 * on_bin: the reading is the rectangular spectrum at the line's bin (metrics.h), where a line
 * on another bin leaks nothing and a line between bins leaks sinc^2 of its distance; else the
 * Hann reading, reached by a line at distance x bins as the Hann window's power response
 * at x (the reading's search within half a bin for the peak is left to the diagnosis'
 * tolerance of the leakage). Envelope lines are read with Hann and reach only each other.
 * Random relative phases: powers add. */
double gw_sig_weight(const struct gw_signatures *s, int key, int j, double bins_per_order,
		     bool on_bin);

/* The grid rpm nearest to rpm (among runs of the load nearest to load_nm; NAN: the most
 * common load), and that load. -ENOENT when there is no run. */
int gw_sig_nearest_op(const struct gw_signatures *s, double rpm, double load_nm,
		      double *op_rpm, double *op_load_nm);

/* Runs of condition cond at exactly (op_rpm, op_load_nm), by increasing severity (for
 * combined: spall severity); returns how many (<= max). */
size_t gw_sig_runs_at(const struct gw_signatures *s, enum gw_sig_cond cond, double op_rpm,
		      double op_load_nm, const struct gw_sig_run **out, size_t max);

#endif
