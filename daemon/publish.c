#define _GNU_SOURCE /* pthread_setname_np */
#include "publish.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zmq.h>

#include "log.h"

/* One message waiting for the thread: its topic frame and its JSON (malloc'd by json_dumps,
 * freed by whoever takes it out). */
struct slot {
	enum gw_topic t;
	char topic[GW_NAME_MAX + 16];
	char *text;
};

/* the daemon's own topics must pass its subscription filter: [daemon] machine is checked
 * to GW_NAME_MAX - 1 characters of the same set */
_Static_assert(GW_MACHINE_NAME_MAX == GW_NAME_MAX - 1, "a machine name must fit a topic");
/* every subscription we accept must fit what a peer may send */
_Static_assert(GW_PUB_MAX_PEER_MSG >= 1 + GW_TOPIC_PREFIX_MAX, "a subscription must fit");

#define load(x) __atomic_load_n(&(x), __ATOMIC_RELAXED)
#define add(x, n) __atomic_fetch_add(&(x), (n), __ATOMIC_RELAXED)

struct gw_pub {
	/* the main thread's */
	char endpoint[256];
	char machine[GW_NAME_MAX];
	uint64_t seq[GW_TOPIC_COUNT];
	uint64_t dropped[GW_TOPIC_COUNT];
	bool curve;
	uint8_t server_public[GW_KEY_BYTES]; /* which key pair, for a reload's comparison */
	bool started;
	/* the thread's once started (the socket migrates with pthread_create's barrier) */
	void *sock;
	pthread_t thread;
	int hwm_applied;
	/* between the two: the SPSC queue (head the main thread's, tail the thread's, each
	 * read by the other with acquire), the eventfds, and relaxed counters */
	struct slot q[GW_PUB_QUEUE];
	size_t head __attribute__((aligned(64)));
	size_t tail __attribute__((aligned(64)));
	int wake_fd, stop_fd;
	int hwm_wanted;
	bool stopping;
	uint64_t sent[GW_TOPIC_COUNT], errors;
	int64_t subscriptions;
	uint64_t refused_foreign, refused_over_limit;
	/* the connections, from the socket's monitor (the thread's, read by the main thread) */
	void *mon;
	char bound[256];            /* ZMQ_LAST_ENDPOINT: what to unbind and bind again */
	int peers_limit;
	int64_t peers_open;
	uint64_t peers_accepted, handshake_failed, accept_failed;
	uint64_t closed_all[GW_PUB_CLOSED_COUNT];
	int refused_since_close;    /* the thread's */
	uint64_t resume_ns;         /* while not 0: unbound, listening again then */
};

static void topic_name(const struct gw_pub *p, enum gw_topic t, char topic[GW_NAME_MAX + 16])
{
	snprintf(topic, GW_NAME_MAX + 16, "%s.%s", gw_topic_kind(t), p->machine);
}

/* Over a limit, every connection goes, the good with the bad: libzmq can neither refuse
 * one connection nor close one, only stop listening, which ends all it accepted. Listening
 * again a second later, the subscribers reconnect by themselves (ZMQ_RECONNECT_IVL).
 * Over GW_PUB_MAX_PEERS connections: a stranger cannot hold more descriptors and buffers,
 * and the daemon keeps the descriptors its own files need. Over GW_PUB_MAX_SUBSCRIPTIONS
 * refused subscriptions: libzmq keeps every subscription a peer sent, applied or not, in a
 * trie of its own (for the unsubscriptions at the end of the connection), walks all of it
 * whenever a connection ends and frees it only with the connection that sent it. */
static void close_all(struct gw_pub *p, enum gw_pub_closed why)
{
	static const char *const what[GW_PUB_CLOSED_COUNT] = {
		[GW_PUB_CLOSED_CONNECTIONS] = "connections",
		[GW_PUB_CLOSED_REFUSED] = "refused subscriptions",
	};
	const int limit = why == GW_PUB_CLOSED_CONNECTIONS ? p->peers_limit
							   : GW_PUB_MAX_SUBSCRIPTIONS;
	const uint64_t n = add(p->closed_all[why], 1) + 1;

	if (zmq_unbind(p->sock, p->bound) < 0) {
		gw_log(LOG_ERR, "publisher: cannot stop listening on %s: %s", p->bound,
		       zmq_strerror(errno));
		return;
	}
	__atomic_store_n(&p->peers_open, 0, __ATOMIC_RELAXED);
	p->refused_since_close = 0;
	p->resume_ns = gw_now_ns() + (uint64_t)GW_PUB_PAUSE_MS * 1000000u;
	/* once, then at every power of two: an attack that goes on is not a log flood */
	if ((n & (n - 1)) == 0)
		gw_log(LOG_WARNING, "publisher: more than %d %s on %s; closed every connection, "
		       "listening again in %d ms (%" PRIu64 " times so far)", limit, what[why],
		       p->bound, GW_PUB_PAUSE_MS, n);
}

static void resume(struct gw_pub *p)
{
	if (zmq_bind(p->sock, p->bound) < 0) {
		gw_log(LOG_ERR, "publisher: cannot listen again on %s: %s; trying again in %d ms",
		       p->bound, zmq_strerror(errno), GW_PUB_PAUSE_MS);
		p->resume_ns = gw_now_ns() + (uint64_t)GW_PUB_PAUSE_MS * 1000000u;
		return;
	}
	p->resume_ns = 0;
	/* what was refused meanwhile came from the connections closed: libzmq forgot it */
	p->refused_since_close = 0;
}

/* What a peer asks for: applied when it is one of our topic prefixes and the limit allows,
 * refused and counted otherwise. In manual mode libzmq applies nothing itself, and
 * ZMQ_SUBSCRIBE / ZMQ_UNSUBSCRIBE act on the pipe the message came from. */
static void take_subscriptions(struct gw_pub *p)
{
	for (;;) {
		unsigned char buf[GW_PUB_MAX_PEER_MSG_CURVE + 1];
		const int n = zmq_recv(p->sock, buf, sizeof buf, ZMQ_DONTWAIT);

		if (n < 0)
			return;
		/* ZMQ_MAXMSGSIZE ends a peer that sends more, so n fits; anything but a
		 * subscription (an XSUB may send data upstream) is not ours */
		if (n < 1 || n > GW_PUB_MAX_PEER_MSG_CURVE || buf[0] > 1 ||
		    !gw_topic_prefix_ok(buf + 1, (size_t)n - 1)) {
			if (n >= 1 && buf[0] == 1) {
				add(p->refused_foreign, 1);
				if (++p->refused_since_close > GW_PUB_MAX_SUBSCRIPTIONS &&
				    !p->resume_ns)
					close_all(p, GW_PUB_CLOSED_REFUSED);
			}
			continue;
		}
		if (buf[0] == 1) {
			if (load(p->subscriptions) >= GW_PUB_MAX_SUBSCRIPTIONS) {
				add(p->refused_over_limit, 1);
				if (++p->refused_since_close > GW_PUB_MAX_SUBSCRIPTIONS &&
				    !p->resume_ns)
					close_all(p, GW_PUB_CLOSED_REFUSED);
				continue;
			}
			if (zmq_setsockopt(p->sock, ZMQ_SUBSCRIBE, buf + 1, (size_t)n - 1) == 0)
				add(p->subscriptions, 1);
		} else if (load(p->subscriptions) > 0 &&
			   zmq_setsockopt(p->sock, ZMQ_UNSUBSCRIBE, buf + 1, (size_t)n - 1) == 0) {
			add(p->subscriptions, -1);
		}
	}
}

/* Send what the queue holds; with the HWM reached for a subscriber, only it loses the
 * message (XPUB drops for that pipe alone). */
static void drain(struct gw_pub *p)
{
	size_t tail = p->tail;
	const size_t head = __atomic_load_n(&p->head, __ATOMIC_ACQUIRE);

	while (tail != head) {
		struct slot *s = &p->q[tail % GW_PUB_QUEUE];

		if (zmq_send(p->sock, s->topic, strlen(s->topic), ZMQ_SNDMORE | ZMQ_DONTWAIT) < 0 ||
		    zmq_send(p->sock, s->text, strlen(s->text), ZMQ_DONTWAIT) < 0)
			add(p->errors, 1);
		else
			add(p->sent[s->t], 1);
		free(s->text);
		s->text = NULL;
		tail++;
		__atomic_store_n(&p->tail, tail, __ATOMIC_RELEASE);
	}
}

/* The monitor's events (two frames each: event and value, endpoint). */
static void take_events(struct gw_pub *p)
{
	for (;;) {
		unsigned char ev[6], ep[256];
		uint16_t what;

		if (zmq_recv(p->mon, ev, sizeof ev, ZMQ_DONTWAIT) < 0)
			return;
		(void)zmq_recv(p->mon, ep, sizeof ep, ZMQ_DONTWAIT);
		memcpy(&what, ev, sizeof what);
		switch (what) {
		case ZMQ_EVENT_ACCEPTED:
			add(p->peers_accepted, 1);
			if (add(p->peers_open, 1) + 1 > p->peers_limit && !p->resume_ns)
				close_all(p, GW_PUB_CLOSED_CONNECTIONS);
			break;
		case ZMQ_EVENT_DISCONNECTED:
			/* after close_all, late ones of the connections it ended */
			if (load(p->peers_open) > 0)
				add(p->peers_open, -1);
			break;
		case ZMQ_EVENT_ACCEPT_FAILED:
			add(p->accept_failed, 1);
			break;
		default: /* the handshake failures */
			add(p->handshake_failed, 1);
			break;
		}
	}
}

static int poll_timeout_ms(const struct gw_pub *p)
{
	const uint64_t now = gw_now_ns();

	if (!p->resume_ns)
		return -1;
	return now >= p->resume_ns ? 0 : (int)((p->resume_ns - now) / 1000000u) + 1;
}

static void *run(void *arg)
{
	struct gw_pub *p = arg;

	(void)pthread_setname_np(pthread_self(), "gw-publish");
	for (;;) {
		zmq_pollitem_t items[4] = { { p->sock, 0, ZMQ_POLLIN, 0 },
					    { NULL, p->wake_fd, ZMQ_POLLIN, 0 },
					    { NULL, p->stop_fd, ZMQ_POLLIN, 0 },
					    { p->mon, 0, ZMQ_POLLIN, 0 } };
		const int hwm = load(p->hwm_wanted);
		uint64_t v;

		if (zmq_poll(items, 4, poll_timeout_ms(p)) < 0 && errno != EINTR) {
			gw_log(LOG_ERR, "publisher: zmq_poll: %s; publishing stops", zmq_strerror(errno));
			return NULL;
		}
		if (items[1].revents && read(p->wake_fd, &v, sizeof v) < 0 && errno != EAGAIN)
			gw_log(LOG_ERR, "publisher: %s", strerror(errno));
		if (hwm != p->hwm_applied) {
			zmq_setsockopt(p->sock, ZMQ_SNDHWM, &hwm, sizeof hwm);
			p->hwm_applied = hwm;
		}
		if (items[3].revents)
			take_events(p);
		if (p->resume_ns && gw_now_ns() >= p->resume_ns)
			resume(p);
		if (items[0].revents)
			take_subscriptions(p);
		drain(p);
		/* a stop sends what was queued before it, then ends */
		if (__atomic_load_n(&p->stopping, __ATOMIC_ACQUIRE)) {
			drain(p);
			return NULL;
		}
	}
}

static int set_options(struct gw_pub *p, int hwm, const struct gw_zapauth_keys *curve,
		       char err[GW_ERR_MAX])
{
	const int one = 1, zero = 0, handshake_ms = GW_PUB_HANDSHAKE_MS;
	const int64_t max_peer = curve ? GW_PUB_MAX_PEER_MSG_CURVE : GW_PUB_MAX_PEER_MSG;
	const char *domain;

	/* what a stranger can make the publisher do: subscriptions are ours to apply (manual
	 * mode), a peer's message is at most a subscription long (a longer one ends its
	 * connection), and a connection that does not finish its handshake in time goes */
	if (zmq_setsockopt(p->sock, ZMQ_SNDHWM, &hwm, sizeof hwm) < 0 ||
	    zmq_setsockopt(p->sock, ZMQ_XPUB_MANUAL, &one, sizeof one) < 0 ||
	    zmq_setsockopt(p->sock, ZMQ_MAXMSGSIZE, &max_peer, sizeof max_peer) < 0 ||
	    zmq_setsockopt(p->sock, ZMQ_HANDSHAKE_IVL, &handshake_ms, sizeof handshake_ms) < 0 ||
	    zmq_setsockopt(p->sock, ZMQ_LINGER, &zero, sizeof zero) < 0) {
		snprintf(err, GW_ERR_MAX, "[publish]: cannot set up the socket: %s",
			 zmq_strerror(errno));
		return -(errno ? errno : EINVAL);
	}
	p->hwm_applied = p->hwm_wanted = hwm;
	if (curve && (zmq_setsockopt(p->sock, ZMQ_CURVE_SERVER, &one, sizeof one) < 0 ||
		      zmq_setsockopt(p->sock, ZMQ_CURVE_SECRETKEY, curve->secret_key, GW_KEY_BYTES) < 0)) {
		const int e = errno;

		snprintf(err, GW_ERR_MAX, "[publish]: cannot make the socket a CURVE server: %s",
			 zmq_strerror(e));
		return -(e ? e : EINVAL);
	}
	/* with CURVE, a domain makes libzmq ask the ZAP handler about every handshake; without,
	 * it makes libzmq refuse ZMTP 1.0 peers (see net/zapauth.h) */
	domain = curve ? GW_ZAP_DOMAIN : GW_ZAP_DOMAIN_PLAINTEXT;
	if (zmq_setsockopt(p->sock, ZMQ_ZAP_DOMAIN, domain, strlen(domain)) < 0) {
		snprintf(err, GW_ERR_MAX, "[publish]: cannot set the ZAP domain: %s",
			 zmq_strerror(errno));
		return -(errno ? errno : EINVAL);
	}
	if (curve) {
		p->curve = true;
		memcpy(p->server_public, curve->public_key, GW_KEY_BYTES);
	}
	return 0;
}

/* The connection limit: GW_PUB_MAX_PEERS, or half the descriptors the process may open if
 * that is less (the other half for the daemon's own files, sockets and libzmq's). */
static int peers_limit(void)
{
	struct rlimit rl;

	if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY &&
	    rl.rlim_cur / 2 < GW_PUB_MAX_PEERS)
		return rl.rlim_cur / 2 > 8 ? (int)(rl.rlim_cur / 2) : 8;
	return GW_PUB_MAX_PEERS;
}

/* The socket's connections counted from its monitor, an inproc PAIR read by the thread.
 * libzmq's end of it blocks its I/O thread when full: ours has no receive limit, and the
 * thread reads it at every turn. */
static int start_monitor(struct gw_pub *p, void *ctx, char err[GW_ERR_MAX])
{
	const int zero = 0;
	char ep[64];

	snprintf(ep, sizeof ep, "inproc://gw-publish-monitor.%p", (void *)p);
	p->peers_limit = peers_limit();
	if (zmq_socket_monitor(p->sock, ep, ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_ACCEPT_FAILED |
			       ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
			       ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
			       ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) < 0 ||
	    !(p->mon = zmq_socket(ctx, ZMQ_PAIR)) ||
	    zmq_setsockopt(p->mon, ZMQ_RCVHWM, &zero, sizeof zero) < 0 ||
	    zmq_setsockopt(p->mon, ZMQ_LINGER, &zero, sizeof zero) < 0 ||
	    zmq_connect(p->mon, ep) < 0) {
		const int e = errno;

		snprintf(err, GW_ERR_MAX, "cannot monitor the publisher's connections: %s",
			 zmq_strerror(e));
		return -(e ? e : EINVAL);
	}
	return 0;
}

static void stop_monitor(struct gw_pub *p)
{
	if (p->sock)
		(void)zmq_socket_monitor(p->sock, NULL, 0);
	if (p->mon)
		zmq_close(p->mon);
	p->mon = NULL;
}

int gw_pub_new(void *zmq_ctx, const char *endpoint, int hwm, const char *machine,
	       const struct gw_zapauth_keys *curve, struct gw_pub **out, char err[GW_ERR_MAX])
{
	struct gw_pub *p = aligned_alloc(64, (sizeof *p + 63) / 64 * 64);
	int r;

	if (!p)
		return -ENOMEM;
	memset(p, 0, sizeof *p);
	p->wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	p->stop_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
	p->sock = zmq_socket(zmq_ctx, ZMQ_XPUB);
	if (p->wake_fd < 0 || p->stop_fd < 0 || !p->sock) {
		snprintf(err, GW_ERR_MAX, "cannot create the publisher: %s",
			 p->sock ? strerror(errno) : zmq_strerror(errno));
		r = -ENOMEM;
		goto fail;
	}
	r = set_options(p, hwm, curve, err);
	if (r < 0)
		goto fail;
	r = start_monitor(p, zmq_ctx, err);
	if (r < 0)
		goto fail;
	if (zmq_bind(p->sock, endpoint) < 0) {
		const int e = errno;

		snprintf(err, GW_ERR_MAX, "[publish] endpoint: cannot bind '%.200s': %s%s", endpoint,
			 zmq_strerror(e),
			 strncmp(endpoint, "ipc://", 6) == 0 ? " (does its directory exist?)" : "");
		r = -(e ? e : EINVAL);
		goto fail;
	}
	snprintf(p->endpoint, sizeof p->endpoint, "%s", endpoint);
	{
		size_t len = sizeof p->bound;

		if (zmq_getsockopt(p->sock, ZMQ_LAST_ENDPOINT, p->bound, &len) < 0)
			snprintf(p->bound, sizeof p->bound, "%s", endpoint);
	}
	gw_pub_set_machine(p, machine);
	r = pthread_create(&p->thread, NULL, run, p);
	if (r) {
		snprintf(err, GW_ERR_MAX, "cannot start the publisher thread: %s", strerror(r));
		r = -r;
		goto fail;
	}
	p->started = true;
	*out = p;
	return 0;
fail:
	stop_monitor(p);
	if (p->sock)
		zmq_close(p->sock);
	if (p->wake_fd >= 0)
		close(p->wake_fd);
	if (p->stop_fd >= 0)
		close(p->stop_fd);
	free(p);
	return r;
}

bool gw_pub_same_security(const struct gw_pub *p, const struct gw_zapauth_keys *curve)
{
	if (!curve)
		return !p->curve;
	return p->curve && !memcmp(p->server_public, curve->public_key, GW_KEY_BYTES);
}

void gw_pub_free(struct gw_pub *p, int linger_ms)
{
	const uint64_t one = 1;

	if (!p)
		return;
	if (p->started) {
		__atomic_store_n(&p->stopping, true, __ATOMIC_RELEASE);
		if (write(p->stop_fd, &one, sizeof one) != sizeof one)
			gw_log(LOG_ERR, "cannot stop the publisher thread: %s", strerror(errno));
		pthread_join(p->thread, NULL);
	}
	/* what the thread did not take (it stopped on an error) */
	for (size_t i = p->tail; i != p->head; i++)
		free(p->q[i % GW_PUB_QUEUE].text);
	stop_monitor(p);
	zmq_setsockopt(p->sock, ZMQ_LINGER, &linger_ms, sizeof linger_ms);
	zmq_close(p->sock);
	close(p->wake_fd);
	close(p->stop_fd);
	free(p);
}

void gw_pub_set_hwm(struct gw_pub *p, int hwm)
{
	const uint64_t one = 1;

	__atomic_store_n(&p->hwm_wanted, hwm, __ATOMIC_RELAXED);
	if (write(p->wake_fd, &one, sizeof one) != sizeof one)
		gw_log(LOG_ERR, "publisher: %s", strerror(errno));
}

void gw_pub_set_machine(struct gw_pub *p, const char *machine)
{
	snprintf(p->machine, sizeof p->machine, "%s", machine);
}

void gw_pub_stamp(const struct gw_pub *p, enum gw_topic t, json_t *msg)
{
	char topic[GW_NAME_MAX + 16], wall[32];
	const double now = gw_wall_now();

	topic_name(p, t, topic);
	gw_format_wall_time(now, wall);
	json_object_set_new(msg, "schema", json_integer(GW_SCHEMA_VERSION));
	json_object_set_new(msg, "topic", json_string(topic));
	json_object_set_new(msg, "machine", json_string(p->machine));
	json_object_set_new(msg, "seq", json_integer((json_int_t)p->seq[t]));
	json_object_set_new(msg, "wall_time", json_string(wall));
	json_object_set_new(msg, "wall_time_ms", json_integer((json_int_t)llround(now * 1e3)));
}

int gw_pub_send(struct gw_pub *p, enum gw_topic t, json_t *msg)
{
	gw_pub_stamp(p, t, msg);
	return gw_pub_send_stamped(p, t, msg);
}

int gw_pub_send_stamped(struct gw_pub *p, enum gw_topic t, json_t *msg)
{
	const size_t head = p->head;
	const uint64_t one = 1;
	struct slot *s;

	/* the seq is spent whether or not the message leaves: a subscriber sees the loss */
	p->seq[t]++;
	if (head - __atomic_load_n(&p->tail, __ATOMIC_ACQUIRE) >= GW_PUB_QUEUE) {
		p->dropped[t]++;
		return -ENOBUFS;
	}
	s = &p->q[head % GW_PUB_QUEUE];
	s->text = json_dumps(msg, JSON_COMPACT | JSON_REAL_PRECISION(10));
	if (!s->text) {
		p->dropped[t]++;
		return -ENOMEM;
	}
	s->t = t;
	topic_name(p, t, s->topic);
	__atomic_store_n(&p->head, head + 1, __ATOMIC_RELEASE);
	if (write(p->wake_fd, &one, sizeof one) != sizeof one && errno != EAGAIN)
		gw_log(LOG_ERR, "publisher: %s", strerror(errno));
	return 0;
}

int gw_pub_subscriptions(const struct gw_pub *p)
{
	return (int)load(p->subscriptions);
}

void gw_pub_stats(const struct gw_pub *p, struct gw_pub_stats *s)
{
	for (int t = 0; t < GW_TOPIC_COUNT; t++) {
		s->published[t] = p->seq[t];
		s->dropped[t] = p->dropped[t];
		s->sent[t] = load(p->sent[t]);
	}
	s->errors = load(p->errors);
	s->queued = (size_t)(p->head - __atomic_load_n(&p->tail, __ATOMIC_ACQUIRE));
	s->subscriptions = gw_pub_subscriptions(p);
	s->refused_foreign = load(p->refused_foreign);
	s->refused_over_limit = load(p->refused_over_limit);
	s->peers_open = (int)load(p->peers_open);
	s->peers_limit = p->peers_limit;
	s->peers_accepted = load(p->peers_accepted);
	s->handshake_failed = load(p->handshake_failed);
	s->accept_failed = load(p->accept_failed);
	for (int w = 0; w < GW_PUB_CLOSED_COUNT; w++)
		s->closed_all[w] = load(p->closed_all[w]);
}

const char *gw_pub_endpoint(const struct gw_pub *p)
{
	return p->endpoint;
}
