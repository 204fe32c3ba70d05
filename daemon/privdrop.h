/* Dropping root: a gearwatchd started as root (by hand, or by an init system without
 * systemd's User=/DynamicUser=) becomes [daemon] user before it opens any input, socket or
 * file, the way chronyd -u and gpsd do. The state directory is created first and given to
 * that user, so that the event log, captures and the control socket stay writable.
 *
 * gw_privdrop_apply(user, state_dir, err):
 *   - root and user set: look the user up, create state_dir (0750) if missing and chown it
 *     (not recursively: older files keep their owner), then initgroups (so that membership
 *     of "audio" still opens ALSA devices), setgid and setuid, and check that root cannot
 *     be regained. 0, or a negative errno with err saying which step failed.
 *   - not root and user set: 0 when it names the current user, else -EPERM with a message
 *     (switching needs root).
 *   - user empty: 0, nothing done (the caller warns when that leaves it running as root).
 * gw_privdrop_check(user, err): the same lookup alone, for --check-config. */
#ifndef GW_PRIVDROP_H
#define GW_PRIVDROP_H

#include "conf/config.h"

int gw_privdrop_apply(const char *user, const char *state_dir, char err[GW_ERR_MAX]);
int gw_privdrop_check(const char *user, char err[GW_ERR_MAX]);

#endif
