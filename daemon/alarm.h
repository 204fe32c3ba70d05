/* Threshold alarms on named features ([alarm.NAME] sections), the alarm state until the
 * diagnosis replaces it.
 *
 * Each rule watches one feature of the analysis results: its level is danger when the value
 * is >= danger, alert when >= alert, else ok (with over_baseline, the value is first turned
 * into dB over the baseline's value of the same feature). A rule changes level only after
 * persist_blocks consecutive blocks agree on the new level, so one noisy block does not flap
 * it. The machine's state is the highest level of its rules; no rule means always ok.
 * Blocks without the feature (or with a non-finite value) leave the rule as it is.
 *
 * A rule on "levels.<sensor>.<level>" (rms, peak, crest, kurtosis, velocity_rms of
 * dsp/levels.h) is fed the levels of every interval instead (the service calls begin,
 * feature, end once per levels interval), so its persist_blocks counts intervals; with
 * over_baseline its reference is the baseline's value of the block feature of the same
 * definition ("<sensor>.<level>", vel_rms for velocity_rms). gw_alarms_new refuses a levels
 * name of no sensor or no level. */
#ifndef GW_ALARM_H
#define GW_ALARM_H

#include <jansson.h>
#include <stdbool.h>

#include "conf/config.h"
#include "featref.h"
#include "net/protocol.h"

struct gw_alarms;

/* baseline may be NULL; -EINVAL when an over_baseline rule finds no positive baseline value
 * (message names the [alarm.NAME] line). */
int gw_alarms_new(const struct gw_config *cfg, const struct gw_featref *baseline,
		  struct gw_alarms **out, char err[GW_ERR_MAX]);
void gw_alarms_free(struct gw_alarms *a);

/* Carry the rule levels of old over to a (rules matched by name), for a reload. */
void gw_alarms_inherit(struct gw_alarms *a, const struct gw_alarms *old);

/* One block: begin, every feature, end. end returns true when the state changed. */
void gw_alarms_begin(struct gw_alarms *a);
void gw_alarms_feature(struct gw_alarms *a, const char *name, double value);
bool gw_alarms_end(struct gw_alarms *a);

enum gw_level gw_alarms_state(const struct gw_alarms *a);
enum gw_level gw_alarms_previous(const struct gw_alarms *a);

/* [{"alarm","feature","value","alert","danger","level","over_baseline"[,"baseline"]}] for
 * every rule that has seen its feature; new reference. */
json_t *gw_alarms_rules_json(const struct gw_alarms *a);

#endif
