/* The ZeroMQ publisher: one XPUB socket bound on [publish] endpoint, multipart messages
 * [topic, JSON] as net/protocol.h describes them, sent by a thread of its own so that
 * processing never waits on the network.
 *
 * gw_pub_send() completes every message with the common header ("schema", "topic",
 * "machine", "seq" per topic from 0, +1 per message, "wall_time" ISO 8601 UTC and
 * "wall_time_ms" Unix time in milliseconds), serializes it and puts it in a queue of
 * GW_PUB_QUEUE messages; it never blocks: with the queue full the message is dropped and
 * counted by topic, its seq spent, so that a subscriber sees the loss. The thread
 * (gw-publish) owns the socket and sends what the queue holds (ZMQ_SNDHWM = [publish] hwm
 * queues per subscriber; a subscriber whose queue is full loses messages, only it).
 *
 * What a stranger can make it do is bounded. It applies the subscriptions itself
 * (ZMQ_XPUB_MANUAL): one of our topic prefixes (gw_topic_prefix_ok) while fewer than
 * GW_PUB_MAX_SUBSCRIPTIONS are, anything else refused and counted, so a stranger's
 * subscriptions never grow the matching. A peer may send at most GW_PUB_MAX_PEER_MSG bytes
 * a message (GW_PUB_MAX_PEER_MSG_CURVE with CURVE, whose handshake needs more;
 * ZMQ_MAXMSGSIZE: a longer one ends its connection) and must finish its handshake within
 * GW_PUB_HANDSHAKE_MS (garbage and silent connections go). At most GW_PUB_MAX_PEERS
 * connections are open at once (half the descriptors RLIMIT_NOFILE allows, if less): one
 * more, and the thread stops listening, which closes them all, and listens again
 * GW_PUB_PAUSE_MS later; the subscribers reconnect by themselves (libzmq can refuse or
 * close no single connection). The same after more than GW_PUB_MAX_SUBSCRIPTIONS refused
 * subscriptions, which libzmq keeps until their connection ends. The connections are
 * counted from the socket's monitor.
 *
 * With a server key pair (curve non-NULL) the socket is a CURVE server in the ZAP domain
 * "gearwatch": every handshake goes to the ZAP handler (daemon/zap.h), which must be
 * running in the same context before this binds; a plaintext or unknown client gets
 * nothing, not even as far as a subscription. */
#ifndef GW_PUBLISH_H
#define GW_PUBLISH_H

#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>

#include "base/clock.h"
#include "conf/config.h"
#include "net/protocol.h"
#include "net/zapauth.h"

#define GW_PUB_QUEUE 1024              /* messages waiting for the publisher thread */
#define GW_PUB_MAX_SUBSCRIPTIONS 1024  /* applied at once, every subscriber together */
#define GW_PUB_MAX_PEER_MSG 64         /* bytes: a subscription (1 + GW_TOPIC_PREFIX_MAX) */
#define GW_PUB_MAX_PEER_MSG_CURVE 512  /* with CURVE: its handshake (INITIATE) is longer */
#define GW_PUB_HANDSHAKE_MS 2000       /* a connection's ZMTP greeting and handshake */
#define GW_PUB_MAX_PEERS 1000          /* connections at once (fewer with few descriptors) */
#define GW_PUB_PAUSE_MS 1000           /* not listening after too many */

struct gw_pub;

int gw_pub_new(void *zmq_ctx, const char *endpoint, int hwm, const char *machine,
	       const struct gw_zapauth_keys *curve, struct gw_pub **out, char err[GW_ERR_MAX]);
/* Whether p was made with curve (NULL: plaintext), so that a reload may keep it. */
bool gw_pub_same_security(const struct gw_pub *p, const struct gw_zapauth_keys *curve);
/* linger_ms: how long queued messages may still leave after the close. */
void gw_pub_free(struct gw_pub *p, int linger_ms);

void gw_pub_set_machine(struct gw_pub *p, const char *machine);
/* A new ZMQ_SNDHWM, set by the thread: libzmq applies it to connections made after that. */
void gw_pub_set_hwm(struct gw_pub *p, int hwm);

/* Add the header to msg (which stays the caller's) and send it. 0 or negative errno. */
int gw_pub_send(struct gw_pub *p, enum gw_topic t, json_t *msg);
/* The same in two steps, for a message that must be on disk, header and all, before it is
 * sent: gw_pub_stamp adds the header (the seq it will go with) and nothing else;
 * gw_pub_send_stamped sends it as it is. */
void gw_pub_stamp(const struct gw_pub *p, enum gw_topic t, json_t *msg);
int gw_pub_send_stamped(struct gw_pub *p, enum gw_topic t, json_t *msg);

/* Subscriptions applied now (so that a replay can wait for its first subscriber). */
int gw_pub_subscriptions(const struct gw_pub *p);

/* Why every connection was closed (see below) */
enum gw_pub_closed { GW_PUB_CLOSED_CONNECTIONS, GW_PUB_CLOSED_REFUSED, GW_PUB_CLOSED_COUNT };

struct gw_pub_stats {
	uint64_t published[GW_TOPIC_COUNT]; /* handed to gw_pub_send (seq), dropped ones too */
	uint64_t dropped[GW_TOPIC_COUNT];   /* of those, dropped: the queue was full */
	uint64_t sent[GW_TOPIC_COUNT];      /* sent by the thread so far */
	uint64_t errors;                    /* zmq_send failures */
	size_t queued;                      /* waiting in the queue now */
	int subscriptions;
	uint64_t refused_foreign;           /* not one of our topic prefixes */
	uint64_t refused_over_limit;        /* ours, beyond GW_PUB_MAX_SUBSCRIPTIONS */
	int peers_open, peers_limit;        /* connections now; at most */
	uint64_t peers_accepted;
	uint64_t handshake_failed;          /* garbage, silence, a refused key */
	uint64_t accept_failed;             /* accept(2) failed: out of descriptors */
	uint64_t closed_all[GW_PUB_CLOSED_COUNT];  /* times every connection was closed */
};
void gw_pub_stats(const struct gw_pub *p, struct gw_pub_stats *s);

const char *gw_pub_endpoint(const struct gw_pub *p);

#endif
