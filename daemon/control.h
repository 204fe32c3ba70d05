/* The control socket of gearwatchd (like chronyd's command socket for chronyc): a local
 * stream socket GW_CONTROL_SOCKET in the state directory, mode 0660, speaking the protocol
 * of net/protocol.h (one command line in, one JSON line out, then the server closes).
 *
 * Bounded like every port a stranger may reach, and never waited on: the connections are
 * non-blocking and read as their bytes come (one descriptor, an epoll set, for the caller's
 * poll); at most GW_CONTROL_MAX_CLIENTS are being read at once (one more is answered
 * "busy" and closed), each has GW_CONTROL_CLIENT_TIMEOUT_MS to send its line
 * (gw_control_tick closes the late ones) and GW_CONTROL_LINE_MAX bytes for it; one request
 * per connection. Only local peers whose uid is root or the daemon's, or whose gid is the
 * daemon's, are served (SO_PEERCRED, checked at accept); others get {"ok": false, "error":
 * "permission denied ..."}. The line is checked (gw_ctl_parse_line) before the handler sees
 * it: a malformed one gets {"ok": false, "error": ...} without reaching it. */
#ifndef GW_CONTROL_H
#define GW_CONTROL_H

#include <jansson.h>
#include <stddef.h>

#include <stdint.h>

#include "base/err.h"
#include "net/protocol.h"

#define GW_CONTROL_MAX_CLIENTS 8
#define GW_CONTROL_ACCEPT_PER_TURN 32

/* Handle a command (arg: its argument, NULL when none); return a new JSON object (the reply;
 * "ok" is added when missing). */
typedef json_t *(*gw_control_fn)(enum gw_ctl_cmd cmd, const char *arg, void *user);

struct gw_control;

int gw_control_new(const char *state_dir, gw_control_fn fn, void *user,
		   struct gw_control **out, char err[GW_ERR_MAX]);
void gw_control_free(struct gw_control *c);   /* closes and unlinks the socket */
/* The descriptor to poll for reading (an epoll set of the socket and its connections). */
int gw_control_fd(const struct gw_control *c);
/* The user pointer handed to fn (after a reload moved the socket to a new owner). */
void gw_control_set_user(struct gw_control *c, void *user);
/* Accept, read and serve what is there; never waits. */
void gw_control_on_readable(struct gw_control *c);
/* Close the connections whose time is up (call it every 100 ms or so). */
void gw_control_tick(struct gw_control *c, uint64_t now_ns);

struct gw_control_stats {
	uint64_t served;
	uint64_t malformed;           /* refused by gw_ctl_parse_line (oversize among them) */
	uint64_t oversize;            /* no newline within GW_CONTROL_LINE_MAX bytes */
	uint64_t timed_out;
	uint64_t refused_busy;        /* GW_CONTROL_MAX_CLIENTS being read already */
	uint64_t refused_permission;
};
void gw_control_stats(const struct gw_control *c, struct gw_control_stats *s);

#endif
