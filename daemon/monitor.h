/* gearwatchd's condition monitor: analysis results -> diagnostic features (dfeat.h) ->
 * diagnosis (diagnosis.h) -> alarm state (alarmstate.h), plus event capture (capture.h),
 * live baseline learning and the control socket (control.h).
 *
 * References (conf/diagref.h, as `gearwatch diagnose` finds them): [baseline] path when it
 * is a learned baseline (gearwatch baseline learn; a plain feature file is left to the
 * threshold alarms), [signatures] path (default: signatures.json beside the configuration
 * file, when it exists). With neither, the stage
 * is off and says so in its status; with signatures only, it compares with the model's
 * healthy signature.
 * Alarm messages (gw_monitor_annotate) gain, besides the threshold rules' fields:
 *   "state": the higher of the rules' and the diagnosis' state, "diagnosis_state",
 *   "acknowledged", "faults": [{component, planet (when known), kind, severity, confidence,
 *   z, evidence: [{feature, order, db_over_baseline}]}], "rpm", "stream_time_s",
 *   "diagnosis": {status, reason, reference, z: {sun, planet, ring}, score, lines,
 *   sensor_faults: [{sensor, kind}]}, "evidence": the alarm state's statistics per
 *   component and their threshold (alarmstate.h gw_alarmstate_json; absent while the
 *   diagnosis is off), "capture": the WAV of the event (or null),
 *   "capture_error" when one failed, "ack_restored" (the level acknowledged before a restart,
 *   see gw_monitor_restore_ack) while it holds, and the publisher adds "seq" and
 *   "wall_time". */
#ifndef GW_MONITOR_H
#define GW_MONITOR_H

#include <jansson.h>
#include <stdbool.h>

#include "conf/config.h"
#include "diag/alarmstate.h"
#include "dsp/analysis.h"
#include "net/protocol.h"
#include "source.h"

struct gw_monitor;

/* eff: the effective configuration (sidecar channel map applied), borrowed: it must outlive
 * the monitor (the service's pipeline owns both and frees the monitor first). full_scale_v:
 * where the samples clip (gw_config_full_scale_v). with_control: open the control socket in
 * the state directory. -EINVAL with err for unreadable references. */
int gw_monitor_new(const struct gw_config *eff, double rate_hz, int channels,
		   double full_scale_v, bool with_control, struct gw_monitor **out,
		   char err[GW_ERR_MAX]);
void gw_monitor_free(struct gw_monitor *d);

/* The diagnosis' own alarm state (ok when d is NULL or the diagnosis is off). */
enum gw_level gw_monitor_state(const struct gw_monitor *d);

/* Carry the alarm state, acknowledge and learning over a reload. */
void gw_monitor_inherit(struct gw_monitor *d, struct gw_monitor *old);

/* After every analysis block; true when the alarm message should go out now (state,
 * acknowledge or sensor faults changed). */
bool gw_monitor_block(struct gw_monitor *d, const struct gw_analysis_result *r);

/* Every acquisition block (pre-trigger ring, capture file), with the analysis' speed state
 * after it (sp, dsp/analysis.h; NULL: none): a tacho that is not ok (flat or chattering)
 * while the machine is not known to stand, for longer than [diagnosis] no_tacho_s since it
 * was last ok, is the sensor fault no_tacho (kept on every diagnosed block until the tacho
 * is ok again, or quiet with a stopped machine). True as above. */
bool gw_monitor_frames(struct gw_monitor *d, const struct gw_block *b,
		       const struct gw_analysis_speed *sp);

/* The last block's diagnosis for its features message: {"status", "reason"} (status as in
 * the alarm message's diagnosis: not_learned says the baseline has not learned the block's
 * speed). New reference. */
json_t *gw_monitor_block_json(const struct gw_monitor *d);

/* rules, rules_prev: the threshold rules' state and previous state, which the message's
 * "state" and "previous" combine with the diagnosis'. */
void gw_monitor_annotate(struct gw_monitor *d, json_t *alarm_msg, enum gw_level rules,
			 enum gw_level rules_prev);

/* The status message's "diagnosis": {state, acknowledged, evidence} (evidence as in the
 * alarm messages, with the design rate the thresholds were derived from), or {state: "off",
 * reason} when the diagnosis is off. New reference. */
json_t *gw_monitor_status_json(const struct gw_monitor *d);

/* The control socket's descriptor (-1 when none) and its service. */
int gw_monitor_control_fd(const struct gw_monitor *d);
void gw_monitor_control_readable(struct gw_monitor *d);
/* The control socket's timeouts (every tick) and its counters as JSON (NULL without one). */
void gw_monitor_control_tick(struct gw_monitor *d, uint64_t now_ns);
json_t *gw_monitor_control_json(const struct gw_monitor *d);
/* A control command (net/protocol.h; arg NULL when none); new reference. */
json_t *gw_monitor_command(struct gw_monitor *d, enum gw_ctl_cmd cmd, const char *arg);

/* Set by a command that changed what the alarm message says (ack) when no recorder is set. */
bool gw_monitor_take_pending(struct gw_monitor *d);

/* The recorder sends and logs the alarm message now; an ack calls it before the control
 * socket replies, so that a confirmed ack is in the event log (0, or negative errno with
 * err: the reply then says "logged": false and why). */
typedef int (*gw_monitor_record_fn)(void *user, char err[GW_ERR_MAX]);
void gw_monitor_set_recorder(struct gw_monitor *d, gw_monitor_record_fn fn, void *user);

/* The last alarm record of the event log before this start: when it says the diagnosis was
 * acknowledged at alert or danger, a raise of the diagnosis to that level or below comes up
 * acknowledged (a restart does not re-raise an alarm the operator already acknowledged),
 * until the state returns to ok or goes higher; a record with "ack_restored" (a run that
 * had not reached the alarm again) carries it on. Returns the level restored (ok: none). */
enum gw_level gw_monitor_restore_ack(struct gw_monitor *d, const json_t *last_alarm);

#endif
