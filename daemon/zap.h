/* gearwatchd's ZAP handler: the authentication of CURVE clients (ZAP 1.0, RFC 27).
 *
 * A REP socket bound on inproc://zeromq.zap.01 in the daemon's ZeroMQ context answers the
 * publisher's handshakes from a thread of its own. A thread, not an item of the main
 * zmq_poll loop: a handshake waits for the answer, and the main loop may be busy for a while
 * (a reload opens files and devices, a turn processes up to 16 blocks); and the handler
 * belongs to the context, not to one publisher, so that a reload that opens a new publisher
 * while the old one still exists does not need a second handler on the same address.
 * libzmq 4.3 lets every CURVE client in when no handler is bound, so the handler is started
 * before the first CURVE publisher binds and lives until the context ends.
 *
 * The allowed list is swapped under a lock (SIGHUP); the decision is gw_zapauth_decide.
 * Every refusal is counted; refusals and admissions are logged, at most 5 lines each per
 * 10 s, with a count of the lines left out, so that a scanning client cannot flood the log. */
#ifndef GW_ZAP_H
#define GW_ZAP_H

#include <stdbool.h>
#include <stdint.h>

#include "conf/config.h"
#include "net/zapauth.h"

/* What [publish] asks for, loaded and checked: the daemon's key pair and the allowed list
 * (enabled false and nothing loaded when CURVE is off). */
struct gw_zap_cfg {
	bool enabled;
	struct gw_zapauth_keys server;
	struct gw_zapauth_list *allowed;
};

/* Load c's key files; refuses a libzmq without CURVE. 0 or negative errno with err. */
int gw_zap_cfg_load(const struct gw_publish_cfg *c, struct gw_zap_cfg *out, char err[GW_ERR_MAX]);
/* Free the list, wipe the secret key. */
void gw_zap_cfg_clear(struct gw_zap_cfg *c);

struct gw_zap;

int gw_zap_start(void *zmq_ctx, struct gw_zap **out, char err[GW_ERR_MAX]);
/* Before zmq_ctx_term. NULL is fine. */
void gw_zap_stop(struct gw_zap *z);

/* Take list (may be NULL: everyone is refused) in place of the current one, which is freed. */
void gw_zap_set_list(struct gw_zap *z, struct gw_zapauth_list *list);

uint64_t gw_zap_allowed(struct gw_zap *z);
uint64_t gw_zap_refused(struct gw_zap *z);
size_t gw_zap_list_size(struct gw_zap *z);

#endif
