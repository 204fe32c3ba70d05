/* The ok / alert / danger state of the diagnosis: evidence over time per component (a
 * one-sided CUSUM on each block's deviation z), thresholds derived from a design false-alarm
 * rate, hysteresis and an acknowledge (docs/theory.md §6, "Alarm state").
 *
 * Every diagnosed block hands over, per component c, its evidence z_c (diagnosis.h; NAN: not
 * diagnosed, which leaves that component's statistics as they are) and the stream time it
 * covers. Its weight is the data it adds: with span_s = t_end - t_start and new_s the part of
 * it after the end of the last block counted (overlapping blocks bring only their hop),
 * l = span_s / unit_s units of data and f = new_s / span_s of them new:
 *
 *     w_z = f sqrt(l) and w_k = f l   when l >= 1 (a long block is l units of data)
 *     w_z = w_k = f sqrt(l)           when l < 1
 *
 * (a short block's z is standardised on its own length: 1/l of them of a steady fault, z
 * about sqrt(l) times a unit block's, add what one unit block adds less (1/sqrt(l) - 1) k,
 * and healthy ones pull harder than a unit block: never more false alarms than designed)
 *
 *     S_c = min(cap, max(0, S_c + w_z z_c - w_k k))                       alert statistic
 *     D_c = min(cap, max(0, D_c + w_z (z_c - (danger_z - alert_z)) - w_k k))   danger statistic
 *
 * with k = alert_z / 2 (tuned to detect a shift of alert_z per unit fastest) and cap = h +
 * alert_z (a fault that has been there for hours clears within (alert_z + hysteresis) / k
 * units of healthy data). A component is alert when S_c >= h, danger when D_c >= h, or when
 * it is alert and the block says its damage alone is danger (severe: the fitted severity
 * reached danger_severity; D_c is then raised to h). A level held stays while its statistic
 * is above 0 and at least h - hysteresis. The state is the worst component's.
 *
 * The threshold h: under health z is taken as a standard normal deviation per unit of data,
 * and h is the one for which Siegmund's approximation of the in-control average run length,
 *     ARL0(h) = (exp(2 k b) - 2 k b - 1) / (2 k^2),   b = h + 1.166   (in units of data)
 * equals n_components * 3600 / (false_alarms_per_h * unit_s): the components' false alarms
 * together come at the design rate.
 *
 * Acknowledge: allowed when the state is above ok; it latches until the state returns to ok
 * (then the next alarm needs a new acknowledge) and is dropped when the state rises above
 * the level that was acknowledged. No allocation after gw_alarmstate_new. */
#ifndef GW_ALARMSTATE_H
#define GW_ALARMSTATE_H

#include <jansson.h>
#include <stdbool.h>

#include "net/protocol.h"

#define GW_ALARMSTATE_MAX_COMPONENTS 8

struct gw_alarmstate_opts {
	double false_alarms_per_h;  /* design rate of healthy raises, all components, > 0 */
	double unit_s;              /* stream seconds of one unit of data, > 0 */
	double alert_z, danger_z;   /* 0 < alert_z <= danger_z */
	double hysteresis;          /* >= 0 */
	int n;                      /* components, 1..GW_ALARMSTATE_MAX_COMPONENTS */
};

/* One analysis block. */
struct gw_alarmstate_block {
	double t_start_s, t_end_s;  /* stream time it covers; a block ending at or before the
				     * last one counted starts a new stream (all of it new) */
	const double *z;            /* n evidences, NAN = not diagnosed */
	const bool *severe;         /* n flags, or NULL */
};

struct gw_alarmstate;

/* -EINVAL for options outside the ranges above, -ENOMEM. */
int gw_alarmstate_new(const struct gw_alarmstate_opts *o, struct gw_alarmstate **out);
void gw_alarmstate_free(struct gw_alarmstate *s);

/* The threshold h of the options (the same for every component and both statistics), and
 * Siegmund's ARL approximation for a standard normal z of mean mu per unit (units of data). */
double gw_alarmstate_threshold(const struct gw_alarmstate *s);
double gw_alarmstate_arl(double h, double k, double mu);

/* One block; returns true when the state or the acknowledge changed. A block whose z are all
 * NAN, or whose span is not positive, changes nothing. */
bool gw_alarmstate_update(struct gw_alarmstate *s, const struct gw_alarmstate_block *b);

/* Carry the statistics, levels and acknowledge of old over (a reload: same components). */
void gw_alarmstate_inherit(struct gw_alarmstate *s, const struct gw_alarmstate *old);

enum gw_level gw_alarmstate_state(const struct gw_alarmstate *s);
bool gw_alarmstate_acked(const struct gw_alarmstate *s);
/* Blocks since the state last changed (0 right after a change). */
unsigned long gw_alarmstate_age(const struct gw_alarmstate *s);

/* Component c (0 <= c < n): its level, its alert statistic S_c and its danger statistic D_c. */
enum gw_level gw_alarmstate_level(const struct gw_alarmstate *s, int c);
double gw_alarmstate_alert_stat(const struct gw_alarmstate *s, int c);
double gw_alarmstate_danger_stat(const struct gw_alarmstate *s, int c);

/* True when every alert statistic is 0: no evidence of a fault at all. */
bool gw_alarmstate_quiet(const struct gw_alarmstate *s);

/* The statistics as messages carry them (new reference, NULL on no memory), names[c] the
 * component's name:
 *   { "threshold": 2.126, "false_alarms_per_h": 0.0001, "unit_s": 16,
 *     "sun": { "alert": 0.0, "danger": 0.0, "level": "ok" }, "planet": { ... }, ... } */
json_t *gw_alarmstate_json(const struct gw_alarmstate *s, const char *const *names);

/* 0; -ENOENT when the state is ok (nothing to acknowledge). */
int gw_alarmstate_ack(struct gw_alarmstate *s);

#endif
