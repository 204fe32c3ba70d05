/* The ok / alert / danger state of one alarm: thresholds, hysteresis, k-of-n persistence and
 * an acknowledge.
 *
 * Every diagnosed block gives one value (the evidence of the worst fault, larger = worse).
 * Its raw level is danger when value >= danger, alert when value >= alert, else ok; a level
 * the state already holds is kept down to its threshold minus hysteresis, so a value
 * wandering around a threshold does not flap. The state is the highest level L such that at
 * least k of the last n raw levels are >= L: it rises once k of n blocks are bad and falls
 * as soon as fewer than k of the last n are (2 of 3: one bad block never raises it, one good
 * block never clears two bad ones in a row). A NAN value (block not diagnosed: speed gate, sensor fault) leaves
 * the state and the window as they are.
 * Acknowledge: allowed when the state is above ok; it latches until the state returns to ok
 * (then the next alarm needs a new acknowledge) and is dropped when the state rises above
 * the level that was acknowledged. */
#ifndef GW_ALARMSTATE_H
#define GW_ALARMSTATE_H

#include <stdbool.h>

#include "net/protocol.h"

#define GW_ALARMSTATE_MAX_N 64

struct gw_alarmstate_opts {
	double alert, danger;   /* danger >= alert */
	double hysteresis;      /* >= 0 */
	int k, n;               /* 1 <= k <= n <= GW_ALARMSTATE_MAX_N */
};

struct gw_alarmstate;

/* -EINVAL for options outside the ranges above, -ENOMEM. */
int gw_alarmstate_new(const struct gw_alarmstate_opts *o, struct gw_alarmstate **out);
void gw_alarmstate_free(struct gw_alarmstate *s);

/* One block; returns true when the state or the acknowledge changed. */
bool gw_alarmstate_update(struct gw_alarmstate *s, double value);

enum gw_level gw_alarmstate_state(const struct gw_alarmstate *s);
bool gw_alarmstate_acked(const struct gw_alarmstate *s);
/* Blocks since the state last changed (0 right after a change). */
unsigned long gw_alarmstate_age(const struct gw_alarmstate *s);

/* 0; -ENOENT when the state is ok (nothing to acknowledge). */
int gw_alarmstate_ack(struct gw_alarmstate *s);

#endif
