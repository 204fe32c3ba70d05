/* gearwatch bridge: the MQTT sink (libmosquitto, driven by this thread's own poll loop).
 *
 * Topics: PREFIX/SITE/MACHINE/{alarm,features,status,levels} carry the daemon's JSON as it
 * came; the alarm retained. PREFIX/SITE/MACHINE/online is "true" (retained) once this
 * connection delivered something of that machine, "false" after its final status and when
 * the bridge stops cleanly; PREFIX/SITE/bridge/CLIENT_ID/online is the bridge's own, "false"
 * as its last will, and PREFIX/SITE/bridge/CLIENT_ID/status its status every
 * [bridge] status_interval_s.
 *
 * Delivery: records leave the spool in order, at most MAX_INFLIGHT unacknowledged; the
 * spool's cursor moves only over a prefix of acknowledged records (PUBACK for QoS 1, written
 * to the socket for QoS 0). A lost connection throws the mosquitto handle away with what it
 * had in flight and reads the spool again from the cursor on the next one, so that what the
 * broker never acknowledged is sent again (QoS 1: at least once) and nothing lives only in
 * libmosquitto's memory. */
#include <errno.h>
#include <jansson.h>
#include <mosquitto.h>
#include <mqtt_protocol.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "bridge.h"
#include "cli.h"

#define MAX_INFLIGHT 256
#define MAX_MACHINES 4096
#define CONNECT_TIMEOUT_S 15

struct inflight {
	uint64_t id;
	int mid;
	uint8_t kind;
	bool acked;
};

struct mq {
	struct gw_bridge *b;
	const struct gw_mqtt_cfg *c;
	int reader;
	struct mosquitto *m;
	int protocol;                 /* MQTT_PROTOCOL_V5 or _V311 */
	bool connected, reset;
	double connect_started, next_attempt, backoff, next_status;
	struct inflight ring[MAX_INFLIGHT];
	size_t head, count;
	char (*seen)[GW_MACHINE_NAME_MAX + 1];   /* every machine delivered since the start */
	bool *online;                            /* ... announced on this connection */
	size_t n_seen;
	char password[512];
	char will_topic[512], status_topic[512];
	char last_error[256];
	uint8_t *buf;
	uint64_t connections;
};

static const char *proto_name(int p)
{
	return p == MQTT_PROTOCOL_V5 ? "5" : "3.1.1";
}

static void set_error(struct mq *q, bool log, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

/* The sink's last error, logged when it differs from the one before (a broker that stays
 * down is one line, not one per attempt). */
static void set_error(struct mq *q, bool log, const char *fmt, ...)
{
	char msg[256];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	if (log && strcmp(msg, q->last_error) != 0)
		gw_bridge_log("%s", msg);
	snprintf(q->last_error, sizeof q->last_error, "%s", msg);
	pthread_mutex_lock(&q->b->lock);
	snprintf(q->b->sink[GW_BRIDGE_MQTT].last_error, sizeof q->b->sink[GW_BRIDGE_MQTT].last_error,
		 "%s", msg);
	q->b->sink[GW_BRIDGE_MQTT].failures++;
	pthread_mutex_unlock(&q->b->lock);
}

static const char *reason(const struct mq *q, int rc)
{
	if (q->protocol == MQTT_PROTOCOL_V5)
		return mosquitto_reason_string(rc);
	return mosquitto_connack_string(rc);
}

static void schedule_retry(struct mq *q)
{
	const double d = gw_bridge_backoff(&q->backoff);

	q->next_attempt = gw_bridge_now_s() + d;
	pthread_mutex_lock(&q->b->lock);
	q->b->sink[GW_BRIDGE_MQTT].connected = false;
	q->b->sink[GW_BRIDGE_MQTT].backoff_s = d;
	pthread_mutex_unlock(&q->b->lock);
}

/* The acknowledged prefix of what is in flight: committed, counted. */
static void advance(struct mq *q)
{
	uint64_t last = 0, n[GW_TOPIC_COUNT] = { 0 };

	while (q->count && q->ring[q->head].acked) {
		const struct inflight *f = &q->ring[q->head];

		last = f->id;
		if (f->kind < GW_TOPIC_COUNT)
			n[f->kind]++;
		q->head = (q->head + 1) % MAX_INFLIGHT;
		q->count--;
	}
	if (!last)
		return;
	gw_spool_commit(q->b->spool, (size_t)q->reader, last);
	pthread_mutex_lock(&q->b->lock);
	for (int k = 0; k < GW_TOPIC_COUNT; k++)
		q->b->sink[GW_BRIDGE_MQTT].delivered[k] += n[k];
	pthread_mutex_unlock(&q->b->lock);
}

static void on_publish(struct mosquitto *m, void *obj, int mid)
{
	struct mq *q = obj;

	(void)m;
	for (size_t i = 0; i < q->count; i++) {
		struct inflight *f = &q->ring[(q->head + i) % MAX_INFLIGHT];

		if (f->mid == mid) {
			f->acked = true;
			break;
		}
	}
	advance(q);
}

static void on_connect(struct mosquitto *m, void *obj, int rc)
{
	struct mq *q = obj;
	const struct gw_mqtt_cfg *c = q->c;

	if (rc != 0) {
		/* a 3.1.1 broker answers a v5 CONNECT with "unacceptable protocol version" */
		if (c->protocol == GW_MQTT_AUTO && q->protocol == MQTT_PROTOCOL_V5 &&
		    (rc == 1 || rc == MQTT_RC_UNSUPPORTED_PROTOCOL_VERSION)) {
			gw_bridge_log("broker %s:%d has no MQTT 5; using 3.1.1", c->host, c->port);
			q->protocol = MQTT_PROTOCOL_V311;
			q->backoff = 0;
			q->next_attempt = gw_bridge_now_s();
			q->reset = true;
			return;
		}
		if (rc == MQTT_RC_BAD_USERNAME_OR_PASSWORD || rc == MQTT_RC_NOT_AUTHORIZED ||
		    (q->protocol != MQTT_PROTOCOL_V5 && (rc == 4 || rc == 5)))
			set_error(q, true, "broker %s:%d refused the connection: %s (username '%s'%s%s); "
				  "check [mqtt] username and password_file", c->host, c->port,
				  reason(q, rc), c->username, c->password_file[0] ? ", password from " : ", no password",
				  c->password_file);
		else
			set_error(q, true, "broker %s:%d refused the connection: %s", c->host, c->port,
				  reason(q, rc));
		q->reset = true;
		schedule_retry(q);
		return;
	}
	q->connected = true;
	q->backoff = 0;
	q->connections++;
	memset(q->online, 0, MAX_MACHINES * sizeof *q->online);
	gw_bridge_log("connected to the broker %s:%d (MQTT %s)%s", c->host, c->port,
		      proto_name(q->protocol), q->connections > 1 ? ", delivering the spool" : "");
	q->last_error[0] = '\0';
	pthread_mutex_lock(&q->b->lock);
	struct gw_bridge_sink_stats *s = &q->b->sink[GW_BRIDGE_MQTT];

	s->connected = true;
	s->backoff_s = 0;
	if (q->connections > 1)
		s->reconnects++;
	snprintf(s->detail, sizeof s->detail, "%s", proto_name(q->protocol));
	pthread_mutex_unlock(&q->b->lock);
	mosquitto_publish(m, NULL, q->will_topic, 4, "true", 1, true);
	q->next_status = gw_bridge_now_s();
}

static void on_disconnect(struct mosquitto *m, void *obj, int rc)
{
	struct mq *q = obj;

	(void)m;
	if (atomic_load(&q->b->stop) && rc == 0)
		return;
	if (q->connected)
		set_error(q, true, "lost the connection to the broker %s:%d: %s; spooling", q->c->host,
			  q->c->port, rc < 128 ? mosquitto_strerror(rc) : mosquitto_reason_string(rc));
	else if (!q->reset)
		set_error(q, true, "cannot connect to the broker %s:%d: %s", q->c->host, q->c->port,
			  rc == MOSQ_ERR_ERRNO ? strerror(errno) : mosquitto_strerror(rc));
	q->connected = false;
	if (!q->reset) {
		q->reset = true;
		schedule_retry(q);
	}
}

/* Forget the handle and what it had in flight: the spool has it all from the cursor on. */
static void drop_handle(struct mq *q)
{
	if (q->m)
		mosquitto_destroy(q->m);
	q->m = NULL;
	q->connected = false;
	q->reset = false;
	q->head = q->count = 0;
	gw_spool_rewind(q->b->spool, (size_t)q->reader);
}

static int read_password(const char *path, char *out, size_t size)
{
	FILE *f;

	out[0] = '\0';
	if (!path[0])
		return 0;
	if (gw_cli_check_input(path))
		return GW_EXIT_FAILURE;
	f = fopen(path, "re");
	if (!f || !fgets(out, (int)size, f)) {
		fprintf(stderr, "%s: [mqtt] password_file %s: %s\n", GW_BRIDGE_WHO, path,
			f ? "empty (the password is its first line)" : strerror(errno));
		if (f)
			fclose(f);
		return GW_EXIT_FAILURE;
	}
	fclose(f);
	out[strcspn(out, "\r\n")] = '\0';
	return 0;
}

int gw_bridge_mqtt_check(const struct gw_config *cfg)
{
	const struct gw_mqtt_cfg *c = &cfg->mqtt;
	const char *files[] = { c->ca_file, c->cert_file, c->key_file };
	char pw[512];

	if (!c->host[0])
		return 0;
	for (size_t i = 0; i < 3; i++)
		if (files[i][0] && gw_cli_check_input(files[i]))
			return GW_EXIT_FAILURE;
	if (!c->cert_file[0] != !c->key_file[0]) {
		fprintf(stderr, "%s: %s: [mqtt] cert_file and key_file go together (a client "
			"certificate and its key)\n", GW_BRIDGE_WHO, cfg->path);
		return GW_EXIT_FAILURE;
	}
	if (c->cert_file[0] && !c->ca_file[0]) {
		fprintf(stderr, "%s: %s: [mqtt] cert_file needs ca_file (TLS)\n", GW_BRIDGE_WHO,
			cfg->path);
		return GW_EXIT_FAILURE;
	}
	if (c->password_file[0] && !c->username[0]) {
		fprintf(stderr, "%s: %s: [mqtt] password_file needs username\n", GW_BRIDGE_WHO,
			cfg->path);
		return GW_EXIT_FAILURE;
	}
	const int st = read_password(c->password_file, pw, sizeof pw);

	memset(pw, 0, sizeof pw);
	return st;
}

static int start_connect(struct mq *q)
{
	const struct gw_mqtt_cfg *c = q->c;
	int rc;

	q->m = mosquitto_new(q->b->client_id, true, q);
	if (!q->m) {
		set_error(q, true, "cannot create an MQTT client: %s", strerror(errno));
		return -1;
	}
	mosquitto_int_option(q->m, MOSQ_OPT_PROTOCOL_VERSION, q->protocol);
	mosquitto_int_option(q->m, MOSQ_OPT_TCP_NODELAY, 1);
	mosquitto_connect_callback_set(q->m, on_connect);
	mosquitto_disconnect_callback_set(q->m, on_disconnect);
	mosquitto_publish_callback_set(q->m, on_publish);
	if (c->username[0])
		mosquitto_username_pw_set(q->m, c->username, q->password[0] ? q->password : NULL);
	if (c->ca_file[0]) {
		rc = mosquitto_tls_set(q->m, c->ca_file, NULL, c->cert_file[0] ? c->cert_file : NULL,
				       c->key_file[0] ? c->key_file : NULL, NULL);
		if (rc != MOSQ_ERR_SUCCESS) {
			set_error(q, true, "TLS with ca_file %s%s%s: %s", c->ca_file,
				  c->cert_file[0] ? ", cert_file " : "", c->cert_file,
				  mosquitto_strerror(rc));
			return -1;
		}
	}
	mosquitto_will_set(q->m, q->will_topic, 5, "false", 1, true);
	q->connect_started = gw_bridge_now_s();
	if (q->b->verbose)
		gw_bridge_log("connecting to the broker %s:%d (MQTT %s%s)", c->host, c->port,
			      proto_name(q->protocol), c->ca_file[0] ? ", TLS" : "");
	rc = mosquitto_connect_async(q->m, c->host, c->port, c->keepalive_s);
	if (rc != MOSQ_ERR_SUCCESS) {
		set_error(q, true, "cannot connect to the broker %s:%d: %s", c->host, c->port,
			  rc == MOSQ_ERR_ERRNO ? strerror(errno) : mosquitto_strerror(rc));
		return -1;
	}
	return 0;
}

static size_t machine_index(struct mq *q, const char *machine)
{
	for (size_t i = 0; i < q->n_seen; i++)
		if (strcmp(q->seen[i], machine) == 0)
			return i;
	if (q->n_seen == MAX_MACHINES)
		return SIZE_MAX;
	snprintf(q->seen[q->n_seen], sizeof q->seen[0], "%s", machine);
	q->online[q->n_seen] = false;
	return q->n_seen++;
}

static void publish_online(struct mq *q, const char *machine, bool on)
{
	char topic[512];

	snprintf(topic, sizeof topic, "%s/%s/%s/online", q->b->prefix, q->b->site, machine);
	mosquitto_publish(q->m, NULL, topic, on ? 4 : 5, on ? "true" : "false", 1, true);
}

/* Records from the spool while the window has room. */
static void pump(struct mq *q)
{
	char err[GW_ERR_MAX], topic[512];

	while (q->connected && !q->reset && q->count < MAX_INFLIGHT) {
		struct gw_spool_rec sr;
		struct gw_bridge_rec r;
		const int got = gw_spool_next(q->b->spool, (size_t)q->reader, &sr, q->buf,
					      GW_SPOOL_RECORD_MAX, err);
		struct inflight *f = &q->ring[(q->head + q->count) % MAX_INFLIGHT];
		int mid = 0, qos, rc;

		if (got <= 0) {
			if (got < 0)
				set_error(q, true, "%s", err);
			return;
		}
		*f = (struct inflight){ .id = sr.id, .kind = GW_TOPIC_COUNT, .acked = true };
		q->count++;
		if (gw_bridge_rec_decode(q->buf, sr.len, &r) < 0) {
			set_error(q, true, "spool record %llu is not a message; skipped",
				  (unsigned long long)sr.id);
			advance(q);
			continue;
		}
		const size_t mi = machine_index(q, r.machine);

		if (mi != SIZE_MAX && !q->online[mi]) {
			publish_online(q, r.machine, true);
			q->online[mi] = true;
		}
		snprintf(topic, sizeof topic, "%s/%s/%s/%s", q->b->prefix, q->b->site, r.machine,
			 gw_topic_kind(r.kind));
		qos = r.kind == GW_TOPIC_ALARM ? 1 :
		      r.kind == GW_TOPIC_FEATURES ? q->c->qos_features : q->c->qos_levels;
		f->kind = (uint8_t)r.kind;
		f->acked = false;
		rc = mosquitto_publish(q->m, &mid, topic, (int)r.json_len, r.json, qos,
				       r.kind == GW_TOPIC_ALARM);
		f->mid = mid;
		if (rc == MOSQ_ERR_OVERSIZE_PACKET || rc == MOSQ_ERR_PAYLOAD_SIZE) {
			set_error(q, true, "%s seq %lld: %zu bytes, more than the broker takes; skipped",
				  topic, (long long)r.seq, r.json_len);
			f->acked = true;
			advance(q);
			continue;
		}
		if (rc != MOSQ_ERR_SUCCESS) {
			set_error(q, true, "publishing to %s: %s", topic, mosquitto_strerror(rc));
			q->reset = true;
			schedule_retry(q);
			return;
		}
		if (r.final && mi != SIZE_MAX) {
			publish_online(q, r.machine, false);
			q->online[mi] = false;
		}
	}
}

static void publish_status(struct mq *q)
{
	json_t *st = gw_bridge_status_json(q->b);
	char *text = json_dumps(st, JSON_COMPACT);

	if (text)
		mosquitto_publish(q->m, NULL, q->status_topic, (int)strlen(text), text, 0, false);
	free(text);
	json_decref(st);
}

/* One round of libmosquitto's I/O, waiting at most timeout_ms for the socket or a wake-up. */
static void io_round(struct mq *q, int wake_fd, int timeout_ms)
{
	struct pollfd p[2] = { { .fd = wake_fd, .events = POLLIN } };
	const int fd = q->m ? mosquitto_socket(q->m) : -1;
	nfds_t n = 1;

	if (fd >= 0) {
		p[1].fd = fd;
		p[1].events = POLLIN | (mosquitto_want_write(q->m) ? POLLOUT : 0);
		n = 2;
	}
	if (poll(p, n, timeout_ms) > 0 && (p[0].revents & POLLIN)) {
		uint64_t v;

		if (read(wake_fd, &v, sizeof v) < 0) {
			/* nothing to read after all */
		}
	}
	if (fd < 0 || !q->m)
		return;
	int rc = MOSQ_ERR_SUCCESS;

	if (p[1].revents & (POLLIN | POLLERR | POLLHUP))
		rc = mosquitto_loop_read(q->m, 64);
	if (rc == MOSQ_ERR_SUCCESS && mosquitto_socket(q->m) >= 0 && mosquitto_want_write(q->m))
		rc = mosquitto_loop_write(q->m, 64);
	if (rc == MOSQ_ERR_SUCCESS && mosquitto_socket(q->m) >= 0)
		mosquitto_loop_misc(q->m);
	/* a failure before CONNACK that no callback reported (a TLS handshake refused) */
	if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_NO_CONN && !q->connected && !q->reset) {
		if (rc == MOSQ_ERR_TLS)
			set_error(q, true, "cannot connect to the broker %s:%d: the TLS handshake failed "
				  "(does [mqtt] ca_file %s hold the CA that signed the broker's "
				  "certificate, and does that name %s?)", q->c->host, q->c->port,
				  q->c->ca_file, q->c->host);
		else
			set_error(q, true, "cannot connect to the broker %s:%d: %s", q->c->host,
				  q->c->port, rc == MOSQ_ERR_ERRNO ? strerror(errno) : mosquitto_strerror(rc));
		q->reset = true;
		schedule_retry(q);
	}
}

/* A clean stop: the machines and the bridge offline (retained), what is in flight given
 * two seconds to be acknowledged, then DISCONNECT (no last will). */
static void stop_cleanly(struct mq *q, int wake_fd)
{
	if (!q->connected || q->reset)
		return;
	for (size_t i = 0; i < q->n_seen; i++)
		publish_online(q, q->seen[i], false);
	mosquitto_publish(q->m, NULL, q->will_topic, 5, "false", 1, true);
	const double until = gw_bridge_now_s() + 2;

	while (gw_bridge_now_s() < until && q->connected && !q->reset &&
	       (q->count || mosquitto_want_write(q->m)))
		io_round(q, wake_fd, 50);
	/* the offline messages themselves: not tracked, so one more round for their PUBACKs */
	for (int i = 0; i < 4 && q->connected && !q->reset; i++)
		io_round(q, wake_fd, 25);
	mosquitto_disconnect(q->m);
	for (int i = 0; i < 4 && q->m && mosquitto_socket(q->m) >= 0; i++)
		io_round(q, wake_fd, 25);
	gw_bridge_log("disconnected from the broker %s:%d", q->c->host, q->c->port);
}

void *gw_bridge_mqtt_thread(void *arg)
{
	struct gw_bridge *b = arg;
	struct mq *q = calloc(1, sizeof *q);
	const int wake_fd = b->wake[GW_BRIDGE_MQTT];

	if (!q)
		return NULL;
	q->b = b;
	q->c = &b->cfg->mqtt;
	q->reader = b->reader[GW_BRIDGE_MQTT];
	q->protocol = q->c->protocol == GW_MQTT_V311 ? MQTT_PROTOCOL_V311 : MQTT_PROTOCOL_V5;
	q->buf = malloc(GW_SPOOL_RECORD_MAX);
	q->seen = calloc(MAX_MACHINES, sizeof *q->seen);
	q->online = calloc(MAX_MACHINES, sizeof *q->online);
	if (!q->buf || !q->seen || !q->online)
		goto out;
	snprintf(q->will_topic, sizeof q->will_topic, "%s/%s/bridge/%s/online", b->prefix, b->site,
		 b->client_id);
	snprintf(q->status_topic, sizeof q->status_topic, "%s/%s/bridge/%s/status", b->prefix,
		 b->site, b->client_id);
	if (read_password(q->c->password_file, q->password, sizeof q->password))
		goto out;
	while (!atomic_load(&b->stop)) {
		const double now = gw_bridge_now_s();
		int timeout = 1000;

		if (q->reset)
			drop_handle(q);
		if (!q->m && now >= q->next_attempt) {
			if (start_connect(q) < 0) {
				drop_handle(q);
				schedule_retry(q);
			}
		} else if (q->m && !q->connected && now - q->connect_started > CONNECT_TIMEOUT_S) {
			set_error(q, true, "no answer from the broker %s:%d within %d s", q->c->host,
				  q->c->port, CONNECT_TIMEOUT_S);
			drop_handle(q);
			schedule_retry(q);
		}
		if (!q->m) {
			const double wait = q->next_attempt - gw_bridge_now_s();

			timeout = wait <= 0 ? 0 : wait < 1 ? (int)(wait * 1000) + 1 : 1000;
		} else if (q->connected) {
			pump(q);
			if (now >= q->next_status) {
				publish_status(q);
				q->next_status = now + b->cfg->bridge.status_interval_s;
			}
		}
		io_round(q, wake_fd, timeout);
	}
	stop_cleanly(q, wake_fd);
out:
	if (q->m)
		mosquitto_destroy(q->m);
	memset(q->password, 0, sizeof q->password);
	free(q->buf);
	free(q->seen);
	free(q->online);
	free(q);
	return NULL;
}
