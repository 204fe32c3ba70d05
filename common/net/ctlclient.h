/* A client of gearwatchd's control socket (protocol.h): one request line out, one line of
 * JSON back, for `gearwatch ctl` and `gearwatch web`'s acknowledge.
 *
 * Blocking and bounded: each exchange waits at most timeout_ms for the answer; a daemon busy
 * reading GW_CONTROL_MAX requests answers "busy: ..." at accept (and closes before reading, so
 * the request may meet a closed socket: that is not a SIGPIPE, and the answer is still read)
 * and is asked again up to attempts times, GW_CTL_BUSY_RETRY_MS apart. Never prints. */
#ifndef GW_NET_CTLCLIENT_H
#define GW_NET_CTLCLIENT_H

#include <stddef.h>

#include "base/err.h"

#define GW_CTL_BUSY_RETRY_MS 250

/* Send line (with its newline) to the socket at path, the reply NUL-terminated into reply
 * (cut at size - 1 bytes). 0 when the daemon answered (ok or not: the caller reads "ok");
 * a negative errno when it did not, with err: the socket's error and the question whether
 * gearwatchd runs with this state directory (-ENOENT, -ECONNREFUSED, -EACCES ...), no answer
 * within timeout_ms (-ETIMEDOUT), closed without an answer (-ECONNRESET). */
int gw_ctl_request(const char *path, const char *line, int timeout_ms, int attempts,
		   char *reply, size_t size, char err[GW_ERR_MAX]);

#endif
