/* The control socket of gearwatchd (like chronyd's command socket for chronyc): a local
 * stream socket GW_CONTROL_SOCKET in the state directory, mode 0660, speaking the protocol
 * of net/protocol.h (one command line in, one JSON line out, then the server closes).
 *
 * The server reads and checks the line itself: an empty line, an unknown command or an
 * argument to a command that takes none gets {"ok": false, "error": ...} without reaching
 * the handler. Only local peers whose uid is root or the daemon's, or whose gid is the
 * daemon's, are served (SO_PEERCRED); others get {"ok": false, "error": "permission denied
 * ..."}. A client has GW_CONTROL_CLIENT_TIMEOUT_MS to send its line, so none can hold up the
 * daemon's loop. */
#ifndef GW_CONTROL_H
#define GW_CONTROL_H

#include <jansson.h>
#include <stddef.h>

#include "base/err.h"
#include "net/protocol.h"

/* Handle a command (arg: its argument, NULL when none); return a new JSON object (the reply;
 * "ok" is added when missing). */
typedef json_t *(*gw_control_fn)(enum gw_ctl_cmd cmd, const char *arg, void *user);

struct gw_control;

int gw_control_new(const char *state_dir, gw_control_fn fn, void *user,
		   struct gw_control **out, char err[GW_ERR_MAX]);
void gw_control_free(struct gw_control *c);   /* closes and unlinks the socket */
int gw_control_fd(const struct gw_control *c);
/* The user pointer handed to fn (after a reload moved the socket to a new owner). */
void gw_control_set_user(struct gw_control *c, void *user);
/* Serve every pending connection. */
void gw_control_on_readable(struct gw_control *c);

#endif
