/* The event log: one JSON object per line appended to DIR/events.jsonl and fsync'd before
 * the call returns, so that what the daemon reports as done (an alarm published, an
 * acknowledge confirmed) is on disk first. The directory is created (0750) when missing.
 * Lines are the alarm messages plus "start", "stop" and "log_resumed" records:
 *   {"event":"start","schema":1,"machine":"rig1","wall_time":"2026-12-14T23:40:00.123Z",...}
 *
 * Never a torn line: an append that fails part way (ENOSPC, EIO, a failing fsync) truncates
 * the file back to where the line began, and gw_eventlog_open cuts a torn last line that a
 * crash (kill -9, power loss) left behind back to the last newline (gw_eventlog_repaired
 * says how many bytes). A failed append is counted as a lost event; the log stays open and
 * the next append tries again (a full disk recovers when space comes back). */
#ifndef GW_EVENTLOG_H
#define GW_EVENTLOG_H

#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>

#include "conf/config.h"

struct gw_eventlog;

int gw_eventlog_open(const char *directory, struct gw_eventlog **out, char err[GW_ERR_MAX]);
void gw_eventlog_close(struct gw_eventlog *l);

/* Append one compact JSON line and fsync. 0 or negative errno (the line is then not in the
 * file at all, and counted lost). */
int gw_eventlog_append(struct gw_eventlog *l, const json_t *event);

/* The same for a record about the log itself ("log_resumed"): a failure is not counted. */
int gw_eventlog_try_append(struct gw_eventlog *l, const json_t *event);

const char *gw_eventlog_path(const struct gw_eventlog *l);

/* Bytes of a torn last line cut at open (0: the file ended with a newline). */
uint64_t gw_eventlog_repaired(const struct gw_eventlog *l);

/* Failed appends since open, those since the last successful one (the current outage), and
 * the errno of the last failure (0 when the last append succeeded). */
uint64_t gw_eventlog_lost(const struct gw_eventlog *l);
uint64_t gw_eventlog_lost_pending(const struct gw_eventlog *l);
int gw_eventlog_last_error(const struct gw_eventlog *l);

/* Mark the current outage reported (after a "log_resumed" record went in). */
void gw_eventlog_clear_pending(struct gw_eventlog *l);

/* The last "alarm" record among the last 1 MiB of the log (new reference), or NULL. Read at
 * start to restore what was acknowledged before a restart. */
json_t *gw_eventlog_last_alarm(const struct gw_eventlog *l);

#endif
