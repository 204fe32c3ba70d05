/* gearwatch bridge: records, clocks, backoff, log lines and the status object. */
#include <errno.h>
#include <jansson.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bridge.h"

static void put64(uint8_t *p, int64_t v)
{
	for (int i = 0; i < 8; i++)
		p[i] = (uint8_t)((uint64_t)v >> (8 * i));
}

static int64_t get64(const uint8_t *p)
{
	uint64_t v = 0;

	for (int i = 7; i >= 0; i--)
		v = v << 8 | p[i];
	return (int64_t)v;
}

long gw_bridge_rec_encode(const struct gw_bridge_rec *r, uint8_t *out, size_t size)
{
	const size_t ml = strlen(r->machine), n = GW_BRIDGE_REC_HDR + ml + r->json_len;

	if (n > size || ml > GW_MACHINE_NAME_MAX)
		return -ENOBUFS;
	out[0] = 1;
	out[1] = (uint8_t)r->kind;
	out[2] = (uint8_t)ml;
	out[3] = r->final ? 1 : 0;
	put64(out + 4, r->run_id);
	put64(out + 12, r->seq);
	put64(out + 20, r->time_ms);
	memcpy(out + GW_BRIDGE_REC_HDR, r->machine, ml);
	memcpy(out + GW_BRIDGE_REC_HDR + ml, r->json, r->json_len);
	return (long)n;
}

int gw_bridge_rec_decode(const uint8_t *in, size_t len, struct gw_bridge_rec *r)
{
	if (len < GW_BRIDGE_REC_HDR || in[0] != 1 || in[1] >= GW_TOPIC_COUNT ||
	    in[2] == 0 || in[2] > GW_MACHINE_NAME_MAX || GW_BRIDGE_REC_HDR + (size_t)in[2] > len)
		return -EINVAL;
	r->kind = (enum gw_topic)in[1];
	r->final = in[3] & 1;
	r->run_id = get64(in + 4);
	r->seq = get64(in + 12);
	r->time_ms = get64(in + 20);
	memcpy(r->machine, in + GW_BRIDGE_REC_HDR, in[2]);
	r->machine[in[2]] = '\0';
	r->json = (const char *)in + GW_BRIDGE_REC_HDR + in[2];
	r->json_len = len - GW_BRIDGE_REC_HDR - in[2];
	return 0;
}

unsigned gw_bridge_class(enum gw_topic kind)
{
	switch (kind) {
	case GW_TOPIC_STATUS:
		return 0;
	case GW_TOPIC_LEVELS:
		return 1;
	case GW_TOPIC_FEATURES:
		return 2;
	default:
		return 3;
	}
}

double gw_bridge_now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

int64_t gw_bridge_wall_ms(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

double gw_bridge_backoff(double *backoff)
{
	static __thread unsigned seed;

	if (!seed)
		seed = (unsigned)(gw_bridge_wall_ms() ^ (int64_t)(uintptr_t)&seed);
	*backoff = *backoff <= 0 ? 1 : *backoff * 2;
	if (*backoff > 60)
		*backoff = 60;
	return *backoff * (0.8 + 0.4 * (double)rand_r(&seed) / RAND_MAX);
}

void gw_bridge_log(const char *fmt, ...)
{
	char line[2048];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(line, sizeof line, fmt, ap);
	va_end(ap);
	/* one write per line: the threads' lines never interleave */
	fprintf(stderr, "%s: %s\n", GW_BRIDGE_WHO, line);
}

static json_t *by_kind(const uint64_t *v)
{
	json_t *o = json_object();

	for (int k = 0; k < GW_TOPIC_COUNT; k++)
		json_object_set_new(o, gw_topic_kind((enum gw_topic)k), json_integer((json_int_t)v[k]));
	return o;
}

static json_t *sink_json(const struct gw_bridge_sink_stats *s, uint64_t spooled)
{
	json_t *o = json_object();

	json_object_set_new(o, "enabled", json_boolean(s->enabled));
	json_object_set_new(o, "connected", json_boolean(s->connected));
	json_object_set_new(o, "reconnects", json_integer((json_int_t)s->reconnects));
	json_object_set_new(o, "failures", json_integer((json_int_t)s->failures));
	json_object_set_new(o, "backoff_s", json_real(s->connected ? 0 : s->backoff_s));
	json_object_set_new(o, "spooled", json_integer((json_int_t)spooled));
	json_object_set_new(o, "delivered", by_kind(s->delivered));
	json_object_set_new(o, "last_error", json_string(s->last_error));
	return o;
}

static uint64_t pending(const struct gw_bridge *b, const struct gw_spool_stats *st, int sink)
{
	return b->reader[sink] >= 0 ? st->pending[b->reader[sink]] : 0;
}

json_t *gw_bridge_status_json(struct gw_bridge *b)
{
	struct gw_spool_stats st;
	json_t *o = json_object(), *sp = json_object(), *m, *p;
	uint64_t dropped[GW_TOPIC_COUNT] = { 0 };

	gw_spool_stats(b->spool, &st);
	for (int k = 0; k < GW_TOPIC_COUNT; k++)
		dropped[k] = st.dropped[gw_bridge_class((enum gw_topic)k)];
	pthread_mutex_lock(&b->lock);
	json_object_set_new(o, "schema", json_integer(GW_SCHEMA_VERSION));
	json_object_set_new(o, "bridge", json_string(b->client_id));
	json_object_set_new(o, "site", json_string(b->site));
	json_object_set_new(o, "wall_time_ms", json_integer(gw_bridge_wall_ms()));
	json_object_set_new(o, "uptime_s", json_real(gw_bridge_now_s() - b->started_s));
	json_object_set_new(o, "received", by_kind(b->received));
	json_object_set_new(o, "invalid", json_integer((json_int_t)b->invalid));
	json_object_set_new(o, "lost_upstream", json_integer((json_int_t)b->lost_upstream));
	json_object_set_new(sp, "bytes", json_integer((json_int_t)st.bytes));
	json_object_set_new(sp, "max_bytes",
			    json_integer((json_int_t)(b->cfg->bridge.spool_max_mb * 1048576.0)));
	json_object_set_new(sp, "records", json_integer((json_int_t)st.records));
	json_object_set_new(sp, "segments", json_integer((json_int_t)st.segments));
	json_object_set_new(sp, "dropped", by_kind(dropped));
	json_object_set_new(sp, "corrupt_bytes", json_integer((json_int_t)st.corrupt_bytes));
	json_object_set_new(sp, "errors", json_integer((json_int_t)b->spool_errors));
	json_object_set_new(sp, "last_error", json_string(b->spool_error));
	json_object_set_new(o, "spool", sp);
	m = sink_json(&b->sink[GW_BRIDGE_MQTT], pending(b, &st, GW_BRIDGE_MQTT));
	json_object_set_new(m, "broker", json_sprintf("%s:%d", b->cfg->mqtt.host, b->cfg->mqtt.port));
	json_object_set_new(m, "protocol", json_string(b->sink[GW_BRIDGE_MQTT].detail));
	json_object_set_new(o, "mqtt", m);
	p = sink_json(&b->sink[GW_BRIDGE_PG], pending(b, &st, GW_BRIDGE_PG));
	json_object_set_new(p, "rows", json_integer((json_int_t)b->sink[GW_BRIDGE_PG].rows));
	json_object_set_new(o, "postgres", p);
	pthread_mutex_unlock(&b->lock);
	return o;
}
