#define _GNU_SOURCE /* asprintf */
/* gearwatch web: the live stream. A thread subscribed to gearwatchd's publish port keeps the
 * last message of each kind per machine (for /api/status while the daemon runs) and turns
 * every message into a Server-Sent Event in a ring that the /events clients read from at
 * their own pace; a client that falls more than the ring behind is told how many it lost. */
#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zmq.h>

#include "cli.h"
#include "web.h"

#define KEEPALIVE_MS 15000      /* a comment to every client: proxies and dead peers */
#define CONNECTED_MS 10000
#define MAX_MACHINES 32
#define MAX_MESSAGE (4 << 20)   /* ZMQ_MAXMSGSIZE: a features message is some 10 kB */

static const char *const kinds[] = { "status", "alarm", "levels", "features" };
#define N_KINDS (sizeof kinds / sizeof kinds[0])

struct event {
	char *text;
	size_t len;
};

struct gw_web_live {
	void *ctx, *sub, *mon;
	bool curve;
	pthread_t thread;
	bool started;
	atomic_int stop;
	void (*wake)(void *user);
	void *user;

	pthread_mutex_t mu;              /* everything below */
	json_t *latest[N_KINDS];         /* machine -> last message */
	struct event ring[GW_WEB_LIVE_EVENTS];
	uint64_t head;                   /* number of the next event */
	int64_t last_status_ms;
	uint64_t received, lost_by_clients;
};

static int kind_index(const char *topic, size_t len, const char **machine, size_t *mlen)
{
	const char *dot = memchr(topic, '.', len);

	if (!dot)
		return -1;
	for (size_t k = 0; k < N_KINDS; k++)
		if ((size_t)(dot - topic) == strlen(kinds[k]) &&
		    memcmp(topic, kinds[k], strlen(kinds[k])) == 0) {
			*machine = dot + 1;
			*mlen = len - (size_t)(dot - topic) - 1;
			return gw_machine_name_ok(*machine, *mlen) ? (int)k : -1;
		}
	return -1;
}

/* Under l->mu: append one event (text is taken over). */
static void push_locked(struct gw_web_live *l, char *text, size_t len)
{
	struct event *e = &l->ring[l->head % GW_WEB_LIVE_EVENTS];

	free(e->text);
	e->text = text;
	e->len = len;
	l->head++;
}

static void push(struct gw_web_live *l, char *text, size_t len)
{
	pthread_mutex_lock(&l->mu);
	push_locked(l, text, len);
	pthread_mutex_unlock(&l->mu);
	if (l->wake)
		l->wake(l->user);
}

/* One message: remembered as the latest of its kind and machine, then queued as
 * "event: KIND\ndata: JSON\n\n" (re-serialized compactly: one line, whatever came in). */
static void take(struct gw_web_live *l, int kind, const char *machine, size_t mlen,
		 const char *body, size_t blen)
{
	json_t *m = json_loadb(body, blen, 0, NULL);
	char name[GW_MACHINE_NAME_MAX + 1], *data, *text;
	int n;

	if (!json_is_object(m)) {
		json_decref(m);
		return;
	}
	snprintf(name, sizeof name, "%.*s", (int)mlen, machine);
	json_object_set_new(m, "time_ms", json_integer(gw_web_now_ms()));
	data = json_dumps(m, JSON_COMPACT);
	if (!data) {
		json_decref(m);
		return;
	}
	n = asprintf(&text, "event: %s\ndata: %s\n\n", kinds[kind], data);
	free(data);
	pthread_mutex_lock(&l->mu);
	l->received++;
	if (kind == 0)
		l->last_status_ms = gw_web_now_ms();
	if (json_object_get(l->latest[kind], name) ||
	    json_object_size(l->latest[kind]) < MAX_MACHINES)
		json_object_set(l->latest[kind], name, m);
	if (n >= 0)
		push_locked(l, text, (size_t)n);
	pthread_mutex_unlock(&l->mu);
	json_decref(m);
	if (n >= 0 && l->wake)
		l->wake(l->user);
}

static void receive(struct gw_web_live *l)
{
	char topic[128];
	int more = 0, n = zmq_recv(l->sub, topic, sizeof topic, ZMQ_DONTWAIT);
	size_t more_size = sizeof more;
	zmq_msg_t body;
	const char *machine;
	size_t mlen;
	int kind;

	if (n < 0)
		return;
	zmq_getsockopt(l->sub, ZMQ_RCVMORE, &more, &more_size);
	if (!more)
		return;
	zmq_msg_init(&body);
	if (zmq_msg_recv(&body, l->sub, 0) >= 0) {
		kind = n <= (int)sizeof topic ? kind_index(topic, (size_t)n, &machine, &mlen) : -1;
		if (kind >= 0)
			take(l, kind, machine, mlen, zmq_msg_data(&body), zmq_msg_size(&body));
	}
	zmq_msg_close(&body);
	while (zmq_getsockopt(l->sub, ZMQ_RCVMORE, &more, &more_size) == 0 && more) {
		zmq_msg_t extra;

		zmq_msg_init(&extra);
		zmq_msg_recv(&extra, l->sub, 0);
		zmq_msg_close(&extra);
	}
}

static void *run(void *arg)
{
	struct gw_web_live *l = arg;
	int64_t last_event = gw_web_now_ms();
	bool warned = false;

	while (!atomic_load(&l->stop)) {
		zmq_pollitem_t items[2] = { { l->sub, 0, ZMQ_POLLIN, 0 }, { l->mon, 0, ZMQ_POLLIN, 0 } };
		const int64_t now = gw_web_now_ms();
		char why[512];

		if (now - last_event >= KEEPALIVE_MS) {
			char *ka = strdup(": keepalive\n\n");

			if (ka)
				push(l, ka, strlen(ka));
			last_event = now;
		}
		if (zmq_poll(items, l->mon ? 2 : 1, 200) <= 0)
			continue;
		if (l->mon && items[1].revents) {
			const int failed = gw_cli_handshake_failed(l->mon, l->curve, why, sizeof why);

			/* said once: libzmq keeps trying, and so does the page */
			if (failed && !warned)
				fprintf(stderr, "gearwatch web: live stream: %s\n", why);
			warned = warned || failed;
		}
		if (items[0].revents & ZMQ_POLLIN) {
			/* at most 64 at a time: the stop flag and the keepalive are seen between */
			for (int i = 0; i < 64; i++) {
				int ev = 0;
				size_t es = sizeof ev;

				if (zmq_getsockopt(l->sub, ZMQ_EVENTS, &ev, &es) < 0 || !(ev & ZMQ_POLLIN))
					break;
				receive(l);
			}
			last_event = gw_web_now_ms();
		}
	}
	return NULL;
}

int gw_web_live_start(const char *endpoint, const char *server_key, const char *client_key,
		      void (*wake)(void *user), void *user, struct gw_web_live **out)
{
	struct gw_web_live *l = calloc(1, sizeof *l);
	int ivl = 100, ivl_max = 2000, hb = 1000, hb_timeout = 3000, zero = 0, hwm = 10000, st;
	int64_t maxmsg = MAX_MESSAGE;

	*out = NULL;
	if (!l) {
		fprintf(stderr, "gearwatch web: out of memory\n");
		return GW_EXIT_FAILURE;
	}
	pthread_mutex_init(&l->mu, NULL);
	for (size_t k = 0; k < N_KINDS; k++)
		l->latest[k] = json_object();
	l->wake = wake;
	l->user = user;
	l->curve = server_key != NULL;
	l->ctx = zmq_ctx_new();
	l->sub = zmq_socket(l->ctx, ZMQ_SUB);
	zmq_setsockopt(l->sub, ZMQ_RECONNECT_IVL, &ivl, sizeof ivl);
	zmq_setsockopt(l->sub, ZMQ_RECONNECT_IVL_MAX, &ivl_max, sizeof ivl_max);
	zmq_setsockopt(l->sub, ZMQ_HEARTBEAT_IVL, &hb, sizeof hb);
	zmq_setsockopt(l->sub, ZMQ_HEARTBEAT_TIMEOUT, &hb_timeout, sizeof hb_timeout);
	zmq_setsockopt(l->sub, ZMQ_LINGER, &zero, sizeof zero);
	zmq_setsockopt(l->sub, ZMQ_RCVHWM, &hwm, sizeof hwm);
	zmq_setsockopt(l->sub, ZMQ_MAXMSGSIZE, &maxmsg, sizeof maxmsg);
	for (size_t k = 0; k < N_KINDS; k++) {
		char prefix[16];

		snprintf(prefix, sizeof prefix, "%s.", kinds[k]);
		zmq_setsockopt(l->sub, ZMQ_SUBSCRIBE, prefix, strlen(prefix));
	}
	st = gw_cli_curve_client(l->sub, server_key, client_key, "gearwatch web");
	if (st)
		goto fail;
	l->mon = gw_cli_handshake_monitor(l->ctx, l->sub);
	if (zmq_connect(l->sub, endpoint) < 0) {
		fprintf(stderr, "gearwatch web: cannot connect to the publish port '%s': %s\n",
			endpoint, zmq_strerror(errno));
		st = GW_EXIT_USAGE;
		goto fail;
	}
	if (pthread_create(&l->thread, NULL, run, l) != 0) {
		fprintf(stderr, "gearwatch web: cannot start the live thread\n");
		st = GW_EXIT_FAILURE;
		goto fail;
	}
	l->started = true;
	*out = l;
	return GW_EXIT_OK;
fail:
	gw_web_live_stop(l);
	return st;
}

void gw_web_live_stop(struct gw_web_live *l)
{
	if (!l)
		return;
	if (l->started) {
		atomic_store(&l->stop, 1);
		pthread_join(l->thread, NULL);
	}
	if (l->mon)
		zmq_close(l->mon);
	if (l->sub)
		zmq_close(l->sub);
	if (l->ctx)
		zmq_ctx_term(l->ctx);
	for (size_t k = 0; k < N_KINDS; k++)
		json_decref(l->latest[k]);
	for (size_t i = 0; i < GW_WEB_LIVE_EVENTS; i++)
		free(l->ring[i].text);
	pthread_mutex_destroy(&l->mu);
	free(l);
}

bool gw_web_live_connected(const struct gw_web_live *l)
{
	struct gw_web_live *m = (struct gw_web_live *)l;
	bool c;

	if (!l)
		return false;
	pthread_mutex_lock(&m->mu);
	c = m->last_status_ms && gw_web_now_ms() - m->last_status_ms < CONNECTED_MS;
	pthread_mutex_unlock(&m->mu);
	return c;
}

json_t *gw_web_live_latest(struct gw_web_live *l, const char *kind)
{
	json_t *copy = NULL;

	if (!l)
		return NULL;
	for (size_t k = 0; k < N_KINDS; k++)
		if (strcmp(kind, kinds[k]) == 0) {
			pthread_mutex_lock(&l->mu);
			if (json_object_size(l->latest[k]))
				copy = json_deep_copy(l->latest[k]);
			pthread_mutex_unlock(&l->mu);
		}
	return copy;
}

size_t gw_web_live_read(struct gw_web_live *l, uint64_t *seq, size_t *off, char *buf,
			size_t max)
{
	size_t n = 0;

	pthread_mutex_lock(&l->mu);
	const uint64_t oldest = l->head > GW_WEB_LIVE_EVENTS ? l->head - GW_WEB_LIVE_EVENTS : 0;

	if (*seq < oldest) {
		const int w = snprintf(buf, max, "event: lost\ndata: {\"events\":%llu}\n\n",
				       (unsigned long long)(oldest - *seq));

		l->lost_by_clients += oldest - *seq;
		*seq = oldest;
		*off = 0;
		n = w > 0 && (size_t)w < max ? (size_t)w : 0;
	}
	while (*seq < l->head && n < max) {
		const struct event *e = &l->ring[*seq % GW_WEB_LIVE_EVENTS];
		size_t take = e->len - *off;

		if (take > max - n)
			take = max - n;
		memcpy(buf + n, e->text + *off, take);
		n += take;
		*off += take;
		if (*off == e->len) {
			(*seq)++;
			*off = 0;
		}
	}
	pthread_mutex_unlock(&l->mu);
	return n;
}

uint64_t gw_web_live_head(struct gw_web_live *l)
{
	uint64_t h;

	pthread_mutex_lock(&l->mu);
	h = l->head;
	pthread_mutex_unlock(&l->mu);
	return h;
}

void gw_web_live_counts(struct gw_web_live *l, uint64_t *received, uint64_t *lost_by_clients)
{
	*received = *lost_by_clients = 0;
	if (!l)
		return;
	pthread_mutex_lock(&l->mu);
	*received = l->received;
	*lost_by_clients = l->lost_by_clients;
	pthread_mutex_unlock(&l->mu);
}
