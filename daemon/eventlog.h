/* The event log: one JSON object per line appended to DIR/events.jsonl and fsync'd before
 * the call returns, so that an alarm that was published is on disk too. The directory is
 * created (0750) when missing. Lines are the published alarm messages plus "start" and
 * "stop" records:
 *   {"event":"start","schema":1,"machine":"rig1","wall_time":"2026-12-14T23:40:00.123Z",...}
 */
#ifndef GW_EVENTLOG_H
#define GW_EVENTLOG_H

#include <jansson.h>

#include "config.h"

struct gw_eventlog;

int gw_eventlog_open(const char *directory, struct gw_eventlog **out, char err[GW_ERR_MAX]);
void gw_eventlog_close(struct gw_eventlog *l);

/* Append one compact JSON line and fsync. 0 or negative errno. */
int gw_eventlog_append(struct gw_eventlog *l, const json_t *event);

const char *gw_eventlog_path(const struct gw_eventlog *l);

#endif
