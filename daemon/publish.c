#include "publish.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zmq.h>

struct gw_pub {
	void *sock;
	char endpoint[256];
	char machine[GW_NAME_MAX];
	uint64_t seq[GW_TOPIC_COUNT];
	uint64_t errors;
	int subscriptions;
	bool curve;
	uint8_t server_public[GW_KEY_BYTES]; /* which key pair, for a reload's comparison */
};

int gw_pub_new(void *zmq_ctx, const char *endpoint, int hwm, const char *machine,
	       const struct gw_zapauth_keys *curve, struct gw_pub **out, char err[GW_ERR_MAX])
{
	struct gw_pub *p = calloc(1, sizeof *p);
	int one = 1, zero = 0;

	if (!p)
		return -ENOMEM;
	p->sock = zmq_socket(zmq_ctx, ZMQ_XPUB);
	if (!p->sock) {
		snprintf(err, GW_ERR_MAX, "cannot create a ZeroMQ socket: %s", zmq_strerror(errno));
		free(p);
		return -ENOMEM;
	}
	zmq_setsockopt(p->sock, ZMQ_SNDHWM, &hwm, sizeof hwm);
	zmq_setsockopt(p->sock, ZMQ_XPUB_VERBOSER, &one, sizeof one);
	zmq_setsockopt(p->sock, ZMQ_LINGER, &zero, sizeof zero);
	if (curve && (zmq_setsockopt(p->sock, ZMQ_CURVE_SERVER, &one, sizeof one) < 0 ||
		      zmq_setsockopt(p->sock, ZMQ_CURVE_SECRETKEY, curve->secret_key, GW_KEY_BYTES) < 0 ||
		      /* a domain makes libzmq ask the ZAP handler about every handshake */
		      zmq_setsockopt(p->sock, ZMQ_ZAP_DOMAIN, "gearwatch", 9) < 0)) {
		int e = errno;

		snprintf(err, GW_ERR_MAX, "[publish]: cannot make the socket a CURVE server: %s",
			 zmq_strerror(e));
		zmq_close(p->sock);
		free(p);
		return -(e ? e : EINVAL);
	}
	if (curve) {
		p->curve = true;
		memcpy(p->server_public, curve->public_key, GW_KEY_BYTES);
	}
	if (zmq_bind(p->sock, endpoint) < 0) {
		int e = errno;

		snprintf(err, GW_ERR_MAX, "[publish] endpoint: cannot bind '%.200s': %s%s", endpoint,
			 zmq_strerror(e),
			 strncmp(endpoint, "ipc://", 6) == 0 ? " (does its directory exist?)" : "");
		zmq_close(p->sock);
		free(p);
		return -(e ? e : EINVAL);
	}
	snprintf(p->endpoint, sizeof p->endpoint, "%s", endpoint);
	gw_pub_set_machine(p, machine);
	*out = p;
	return 0;
}

bool gw_pub_same_security(const struct gw_pub *p, const struct gw_zapauth_keys *curve)
{
	if (!curve)
		return !p->curve;
	return p->curve && !memcmp(p->server_public, curve->public_key, GW_KEY_BYTES);
}

void gw_pub_free(struct gw_pub *p, int linger_ms)
{
	if (!p)
		return;
	zmq_setsockopt(p->sock, ZMQ_LINGER, &linger_ms, sizeof linger_ms);
	zmq_close(p->sock);
	free(p);
}

void gw_pub_set_hwm(struct gw_pub *p, int hwm)
{
	zmq_setsockopt(p->sock, ZMQ_SNDHWM, &hwm, sizeof hwm);
}

void gw_pub_set_machine(struct gw_pub *p, const char *machine)
{
	snprintf(p->machine, sizeof p->machine, "%s", machine);
}

static void topic_name(const struct gw_pub *p, enum gw_topic t, char topic[GW_NAME_MAX + 16])
{
	snprintf(topic, GW_NAME_MAX + 16, "%s.%s", gw_topic_kind(t), p->machine);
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
	char topic[GW_NAME_MAX + 16];
	char *text;
	int r = 0;

	topic_name(p, t, topic);
	p->seq[t]++;
	text = json_dumps(msg, JSON_COMPACT | JSON_REAL_PRECISION(10));
	if (!text) {
		p->errors++;
		return -ENOMEM;
	}
	if (zmq_send(p->sock, topic, strlen(topic), ZMQ_SNDMORE | ZMQ_DONTWAIT) < 0 ||
	    zmq_send(p->sock, text, strlen(text), ZMQ_DONTWAIT) < 0) {
		r = -errno;
		p->errors++;
	}
	free(text);
	return r;
}

void *gw_pub_socket(struct gw_pub *p)
{
	return p->sock;
}

void gw_pub_on_readable(struct gw_pub *p)
{
	for (;;) {
		unsigned char buf[256];
		int n = zmq_recv(p->sock, buf, sizeof buf, ZMQ_DONTWAIT);

		if (n < 0)
			return;
		if (n >= 1 && buf[0] == 1)
			p->subscriptions++;
		else if (n >= 1 && buf[0] == 0 && p->subscriptions > 0)
			p->subscriptions--;
	}
}

int gw_pub_subscriptions(const struct gw_pub *p)
{
	return p->subscriptions;
}

uint64_t gw_pub_sent(const struct gw_pub *p, enum gw_topic t)
{
	return p->seq[t];
}

uint64_t gw_pub_errors(const struct gw_pub *p)
{
	return p->errors;
}

const char *gw_pub_endpoint(const struct gw_pub *p)
{
	return p->endpoint;
}
