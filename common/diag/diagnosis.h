/* Diagnosis of one analysis block (docs/theory.md §6): which component, which fault, how bad,
 * how sure, and the evidence.
 *
 * Reference: the learned healthy baseline (baseline.h): each diagnostic feature's centre c_i
 * and robust spread s_i at the block's speed and length (its speed bin of blocks of its
 * carrier revolutions, or interpolated with a learned neighbour of that length). A block
 * whose speed bin the baseline has not learned at its length gets status NOT_LEARNED ("not
 * learned at this speed", the length, the bin and its block count in the reason), no faults and
 * score NAN: never another bin's levels, never a false alarm; so does a block whose speed
 * range spans more than two bins (the bins hold blocks within one). Without a baseline, the model's healthy signature at
 * the nearest grid speed, raised to the block's own noise floor (the median of its
 * diagnostic lines), with spread model_spread_db; the result says reference "model".
 * Observed deviation d_i = x_i - c_i (dB), z_i = d_i / max(s_i, spread_floor_db).
 *
 * Matching: the signatures (signature.h) give, per line, the excess power a planet spall and
 * a sun crack of each grid severity add to what this block's analysis reads there: the line's
 * own excess plus what its neighbours leak into the reading at the block's resolution
 * (gw_sig_weight; made again when the operating point or the resolution changes). For a spall
 * of severity a and a crack of severity b the predicted deviation is
 *   p_i(a, b) = 10 log10(10^(c_i/10) + E_spall,i(a) + E_crack,i(b)) - c_i
 * (excess powers add to the reference level; between grid severities the excess power is
 * interpolated log-log, below the smallest it falls as severity squared). The leaked part
 * of E may be 6 dB off either way: the residual r_i is the deviation's distance from that
 * range. The misfit is chi2(a, b) = sum_i rho(r_i / s_i) with Huber's rho (quadratic to 3,
 * linear beyond); (a, b) is scanned over 0 and a log grid. Evidence of a component is the
 * misfit it removes given the best choice of the other: z_planet = sqrt(min_b chi2(0, b) -
 * chi2(a*, b*)), z_sun = sqrt(min_a chi2(a, 0) - chi2(a*, b*)). A ring fault (no model
 * signature) is a free common rise A >= 0 of the ring-family lines after the best (a*, b*).
 * Without a usable signature (none, or none predicting a rise of any line of the block) a
 * component's z is the misfit a free common rise of its own lines removes. Envelope lines are
 * not matched at a resolution coarser than the signatures'.
 *
 * The one definition of the values every view shows (docs/theory.md §6):
 *   severity      seed units (1 = the seed's defect): the minimum of the profile misfit
 *                 m(a) = min_b chi2(a, b) (planet; m(b) for the sun), refined between scan
 *                 points by a parabola in log severity; NAN (null) for the ring and without
 *                 a usable signature
 *   severity_low, severity_high  where m is within 1 of that minimum; severity_high NAN
 *                 (null) when the interval reaches the top of the scan
 *   rise_db       the median deviation of the component's lines at least 2 spreads above the
 *                 reference (0: none): the evidence in dB, also when severity is unknown
 *   confidence    (1 - exp(-z^2 / (2 alert_z^2))) x z^2 / chi2_without, in [0, 1]:
 *                 chi2_without the misfit the best explanation without this component
 *                 leaves (min_b chi2(0, b), min_a chi2(a, 0), the ring lines' at (a*, b*),
 *                 or the component's own lines against the reference without signatures)
 *   evidence      the lines (at least 2 spreads above the reference) whose misfit the
 *                 component removes most
 * Which planet: the analysis result carries no planet-separated average, so planet is 0.
 *
 * Gating: rpm_mean below min_rpm, or the speed changing faster than max_rpm_per_s, gives
 * status GATED with the reason, no faults and score NAN (checked before NOT_LEARNED). Sensor faults: an accelerometer
 * whose standard deviation is below flat_g (flat line) or whose peak reaches clip_fraction of
 * the full scale (clipping; only integer samples have one: see gw_diag_new) gives status
 * SENSOR_FAULT (never a gear fault); no tacho is
 * reported by gw_diag_no_tacho for a stream that gives no analysis block.
 * Faults are listed when z >= alert_z; the alarm state (alarmstate.h) takes z and severe per
 * component (severe: a listed fault whose severity reaches danger_severity); score is the
 * largest z, raised to danger_z when a component is severe. */
#ifndef GW_DIAGNOSIS_H
#define GW_DIAGNOSIS_H

#include <stdbool.h>
#include <stddef.h>

#include <jansson.h>

#include "base/err.h"
#include "diag/alarmstate.h"
#include "diag/baseline.h"
#include "diag/dfeat.h"
#include "diag/signature.h"
#include "dsp/rig.h"

#define GW_DIAG_MAX_EVIDENCE 5

struct gw_diag_evidence {
	char feature[GW_DFEAT_NAME_MAX];
	double order;              /* carrier orders */
	double db_over_baseline;
};

struct gw_diag_fault {
	enum gw_dgroup component;
	int planet;                /* 1-based; 0 = unknown */
	const char *kind;          /* "spall", "crack", "local" */
	double severity;           /* seed units (1 = the seed's defect); NAN = unknown */
	double severity_low, severity_high; /* misfit within 1 of its minimum; NAN = unknown
				    * (severity_high also when the interval reaches the scan's top) */
	double rise_db;            /* median rise over the reference of the component's lines
				    * at least 2 spreads above it, dB (0: none): the evidence
				    * when the severity is unknown */
	double confidence;         /* 0..1, see above */
	double z;
	size_t n_evidence;
	struct gw_diag_evidence evidence[GW_DIAG_MAX_EVIDENCE];
};

enum gw_diag_status { GW_DIAG_DIAGNOSED, GW_DIAG_GATED, GW_DIAG_SENSOR_FAULT,
		      GW_DIAG_NOT_LEARNED };
/* "diagnosed", "gated", "sensor_fault", "not_learned" */
const char *gw_diag_status_name(enum gw_diag_status s);

struct gw_diag_sensor_fault {
	char sensor[GW_NAME_MAX];  /* sensor name, or "tacho" */
	const char *kind;          /* "flat_line", "clipping", "no_tacho" */
};

struct gw_diag_result {
	enum gw_diag_status status;
	char reason[384];          /* why gated / which sensor, "" when diagnosed */
	const char *reference;     /* "baseline" or "model" */
	double rpm;
	double z[GW_DGROUP_COUNT]; /* evidence per component, NAN when not diagnosed */
	double score;              /* the largest z, danger_z when severe; NAN when not diagnosed */
	bool severe[GW_DGROUP_COUNT]; /* a listed fault whose severity reached danger_severity */
	size_t n_lines;            /* lines compared */
	size_t n_faults;
	struct gw_diag_fault fault[GW_DGROUP_COUNT];
	size_t n_sensor_faults;
	struct gw_diag_sensor_fault sensor_fault[GW_MAX_SENSORS + 1];
};

/* [diagnosis] of the configuration (conf/config.h embeds it). */
struct gw_diagnosis_cfg {
	double min_rpm;              /* blocks slower than this are reported, not diagnosed */
	double max_rpm_per_s;        /* blocks accelerating faster are reported, not diagnosed */
	double alert_z, danger_z;    /* evidence (robust z) for alert / danger */
	double danger_severity;      /* interpolated severity that is danger regardless of z */
	double hysteresis_z;         /* a level clears only below its threshold minus this */
	double false_alarms_per_h;   /* design rate of healthy raises (alarmstate.h) */
	double evidence_unit_s;      /* stream seconds of one unit of evidence (alarmstate.h) */
	double spread_floor_db;      /* smallest robust spread of a baseline feature */
	double model_spread_db;      /* spread assumed when comparing with the model only */
	double bin_rpm;              /* speed bin width of a learned baseline */
	double learn_s;              /* default duration of `gearwatch ctl learn-baseline` */
	double flat_g;               /* accelerometer standard deviation below this: flat line */
	double clip_fraction;        /* peak above this fraction of full_scale_v: clipping */
	double no_tacho_s;           /* frames but no analysis block for this long: no tacho */
};

/* What [diagnosis] must satisfy beyond each key's range: danger_z >= alert_z (the alarm
 * state's own rule, alarmstate.h). 0, or -EINVAL with c naming the keys. */
int gw_diagnosis_cfg_check(const struct gw_diagnosis_cfg *o, struct gw_check *c);

/* The alarm state's options that [diagnosis] gives (design false-alarm rate, unit of
 * evidence, evidence thresholds, hysteresis; one statistic per component, GW_DGROUP_COUNT):
 * the daemon's and `gearwatch diagnose`'s state rise and fall alike. */
void gw_diagnosis_alarm_opts(const struct gw_diagnosis_cfg *o, struct gw_alarmstate_opts *out);

struct gw_diag;

/* o: the [diagnosis] settings (copied). full_scale_v: the volts at which the samples clip
 * (conf/config.h gw_config_full_scale_v), INFINITY for samples that cannot clip (float
 * recordings). baseline and sig are borrowed and may be NULL, not both (-EINVAL with err).
 * -ENOMEM. */
int gw_diag_new(const struct gw_diagnosis_cfg *o, double full_scale_v,
		const struct gw_baseline *baseline, const struct gw_signatures *sig,
		struct gw_diag **out, char err[GW_ERR_MAX]);
void gw_diag_free(struct gw_diag *d);

/* "baseline" or "model": what deviations are measured against. */
const char *gw_diag_reference(const struct gw_diag *d);

/* Diagnose one block. No allocation. */
void gw_diag_block(struct gw_diag *d, const struct gw_dvec *v, struct gw_diag_result *out);

/* One fault as every message and view carries it (new reference, NULL on no memory): the
 * daemon's alarm and status, `gearwatch diagnose --json`, and what top and the example
 * clients read:
 *   { "component": "planet", "kind": "spall", "severity": 1.01, "severity_low": 0.89,
 *     "severity_high": 1.16, "rise_db": 22.5, "confidence": 0.74, "z": 48.2,
 *     "evidence": [ { "feature": "ring_a.planet.m1k-2j-1", "order": 58.583,
 *                     "db_over_baseline": 31.4 }, ... ] }
 * "planet" (1-based) only when known; severity, severity_low, severity_high null when
 * unknown (severity_high also when the interval reaches the top of the scan): never NaN. */
json_t *gw_diag_fault_json(const struct gw_diag_fault *f);

/* The faults of r: an array of gw_diag_fault_json (new reference). */
json_t *gw_diag_faults_json(const struct gw_diag_result *r);

/* The same fault as one line of text: "planet spall sev 1 [0.89-1.2] conf 0.74", or
 * "planet local sev unknown (+12.5 dB) conf 0.40"; an open interval ends "[0.89-]". */
void gw_diag_fault_text(const struct gw_diag_fault *f, char *out, size_t size);

/* A fault back from its JSON (a subscriber's view: no evidence); -EINVAL without a known
 * component or a kind. Missing numbers are NAN. */
int gw_diag_fault_from_json(const json_t *o, struct gw_diag_fault *f);

/* Everything else of the result: status, reason, reference, rpm, z per component, score,
 * lines, sensor_faults [{sensor, kind}]. New reference. */
json_t *gw_diag_status_json(const struct gw_diag_result *r);

/* The result for a stream that has given no analysis block for `seconds`. */
void gw_diag_no_tacho(double seconds, struct gw_diag_result *out);

#endif
