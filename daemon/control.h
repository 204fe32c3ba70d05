/* The control socket of gearwatchd (like chronyd's command socket for chronyc): a local
 * stream socket "control.sock" in the state directory, mode 0660.
 *
 * Protocol: the client sends one line, "ack", "status" or "learn-baseline [SECONDS]", and
 * gets one line of JSON back, then the server closes:
 *   {"ok": true, ...}  or  {"ok": false, "error": "what went wrong"}
 * Only local peers whose uid is root or the daemon's, or whose gid is the daemon's, are
 * served (SO_PEERCRED); others get {"ok": false, "error": "permission denied ..."}.
 * A client has 200 ms to send its line, so none can hold up the daemon's loop. */
#ifndef GW_CONTROL_H
#define GW_CONTROL_H

#include <jansson.h>
#include <stddef.h>

#include "io/config.h"

#define GW_CONTROL_SOCKET "control.sock"

/* Handle a command; return a new JSON object (the reply; "ok" is added when missing). */
typedef json_t *(*gw_control_fn)(const char *cmd, const char *arg, void *user);

struct gw_control;

/* The socket path for a state directory; -ENAMETOOLONG when it does not fit sun_path. */
int gw_control_path_for(const char *state_dir, char *out, size_t size);

int gw_control_new(const char *state_dir, gw_control_fn fn, void *user,
		   struct gw_control **out, char err[GW_ERR_MAX]);
void gw_control_free(struct gw_control *c);   /* closes and unlinks the socket */
int gw_control_fd(const struct gw_control *c);
/* The user pointer handed to fn (after a reload moved the socket to a new owner). */
void gw_control_set_user(struct gw_control *c, void *user);
/* Serve every pending connection. */
void gw_control_on_readable(struct gw_control *c);

#endif
