/* The ZeroMQ publisher: one XPUB socket bound on [publish] endpoint, multipart messages
 * [topic, JSON] as net/protocol.h describes them.
 *
 * gw_pub_send() completes every message with the common header: "schema", "topic",
 * "machine", "seq" (per topic, from 0, +1 per message, so a subscriber sees what it lost),
 * "wall_time" (ISO 8601 UTC) and "wall_time_ms" (Unix time in milliseconds).
 * Sending never blocks: ZMQ_SNDHWM = [publish] hwm queues per subscriber, and a subscriber
 * whose queue is full loses messages (only it, the others keep theirs; its sequence numbers
 * show the loss, and `gearwatch subscribe` reports it). Errors of zmq_send are counted.
 * The XPUB side reports subscriptions (ZMQ_XPUB_VERBOSER): gw_pub_subscriptions() counts the
 * active ones, so that a replay can wait for its first subscriber.
 * With a server key pair (curve non-NULL) the socket is a CURVE server in the ZAP domain
 * "gearwatch": every handshake goes to the ZAP handler (daemon/zap.h), which must be running
 * in the same context before this binds; a plaintext or unknown client gets nothing. */
#ifndef GW_PUBLISH_H
#define GW_PUBLISH_H

#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>

#include "base/clock.h"
#include "conf/config.h"
#include "net/protocol.h"
#include "net/zapauth.h"

struct gw_pub;

int gw_pub_new(void *zmq_ctx, const char *endpoint, int hwm, const char *machine,
	       const struct gw_zapauth_keys *curve, struct gw_pub **out, char err[GW_ERR_MAX]);
/* Whether p was made with curve (NULL: plaintext), so that a reload may keep it. */
bool gw_pub_same_security(const struct gw_pub *p, const struct gw_zapauth_keys *curve);
/* linger_ms: how long queued messages may still leave after the close. */
void gw_pub_free(struct gw_pub *p, int linger_ms);

void gw_pub_set_machine(struct gw_pub *p, const char *machine);
/* A new ZMQ_SNDHWM: libzmq applies it to connections made after the call only. */
void gw_pub_set_hwm(struct gw_pub *p, int hwm);

/* Add the header to msg (which stays the caller's) and send it. 0 or negative errno. */
int gw_pub_send(struct gw_pub *p, enum gw_topic t, json_t *msg);
/* The same in two steps, for a message that must be on disk, header and all, before it is
 * sent: gw_pub_stamp adds the header (the seq it will go with) and nothing else;
 * gw_pub_send_stamped sends it as it is. */
void gw_pub_stamp(const struct gw_pub *p, enum gw_topic t, json_t *msg);
int gw_pub_send_stamped(struct gw_pub *p, enum gw_topic t, json_t *msg);

/* The socket for zmq_poll (ZMQ_POLLIN: subscriptions); call gw_pub_on_readable then. */
void *gw_pub_socket(struct gw_pub *p);
void gw_pub_on_readable(struct gw_pub *p);

int gw_pub_subscriptions(const struct gw_pub *p);
uint64_t gw_pub_sent(const struct gw_pub *p, enum gw_topic t);
uint64_t gw_pub_errors(const struct gw_pub *p);
const char *gw_pub_endpoint(const struct gw_pub *p);

#endif
