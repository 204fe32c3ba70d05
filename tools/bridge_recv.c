/* gearwatch bridge: the receiver. Drains the SUB socket into the spool, giving each message
 * its publisher-run id.
 *
 * A run id tells one run of a daemon from the next, whose seq start again at 0, so that
 * (machine, run id, kind, seq) names one message for ever (the historian's key). It is the
 * wall_time_ms of the first message the bridge saw of that run, kept per machine in
 * STATE/runs (lines "machine run_id last_seq_alarm last_seq_features last_seq_status
 * last_seq_levels", -1 for none), written once a second when it changed, so that a
 * restarted bridge continues the daemon's run rather than start a new one. A seq at or below
 * the last one of its kind is a new run, unless another kind already started that run. */
#include <errno.h>
#include <inttypes.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zmq.h>

#include "bridge.h"
#include "cli.h"

#define MAX_MACHINES 4096

struct run {
	char machine[GW_MACHINE_NAME_MAX + 1];
	int64_t run_id;
	int64_t last[GW_TOPIC_COUNT];
	bool fresh[GW_TOPIC_COUNT];  /* the run was renewed by another kind since this kind's last */
};

struct gw_bridge_recv {
	void *ctx, *sub, *mon;
	bool curve;
	struct run *runs;
	size_t n_runs;
	bool runs_dirty;
	char runs_path[4200];
	uint8_t *buf;
	size_t buf_size;
};

static void load_runs(struct gw_bridge_recv *r)
{
	FILE *f = fopen(r->runs_path, "re");
	char line[256];

	if (!f)
		return;
	while (fgets(line, sizeof line, f) && r->n_runs < MAX_MACHINES) {
		struct run *u = &r->runs[r->n_runs];
		long long v[1 + GW_TOPIC_COUNT];
		char *save = NULL, *name = strtok_r(line, " \n", &save), *end;
		int n = 0;

		for (char *t; n < 1 + GW_TOPIC_COUNT && (t = strtok_r(NULL, " \n", &save)); n++) {
			errno = 0;
			v[n] = strtoll(t, &end, 10);
			if (errno || *end)
				break;
		}
		/* a damaged line: that machine starts a new run, nothing worse */
		if (!name || n != 1 + GW_TOPIC_COUNT || !gw_machine_name_ok(name, strlen(name)))
			continue;
		memset(u, 0, sizeof *u);
		snprintf(u->machine, sizeof u->machine, "%s", name);
		u->run_id = v[0];
		for (int k = 0; k < GW_TOPIC_COUNT; k++)
			u->last[k] = v[1 + k];
		r->n_runs++;
	}
	fclose(f);
}

static void save_runs(struct gw_bridge_recv *r)
{
	char tmp[4300];
	FILE *f;

	if (!r->runs_dirty)
		return;
	snprintf(tmp, sizeof tmp, "%s.tmp", r->runs_path);
	f = fopen(tmp, "we");
	if (!f)
		return;
	for (size_t i = 0; i < r->n_runs; i++) {
		const struct run *u = &r->runs[i];

		fprintf(f, "%s %lld", u->machine, (long long)u->run_id);
		for (int k = 0; k < GW_TOPIC_COUNT; k++)
			fprintf(f, " %lld", (long long)u->last[k]);
		fputc('\n', f);
	}
	if (fflush(f) == 0 && fsync(fileno(f)) == 0 && fclose(f) == 0) {
		if (rename(tmp, r->runs_path) == 0)
			r->runs_dirty = false;
		return;
	}
	fclose(f);
}

/* The run id of a message; counts a jump in seq as lost upstream. */
static int64_t run_of(struct gw_bridge *b, struct gw_bridge_recv *r, const char *machine,
		      enum gw_topic kind, int64_t seq, int64_t wall_ms)
{
	struct run *u = NULL;

	for (size_t i = 0; i < r->n_runs; i++)
		if (strcmp(r->runs[i].machine, machine) == 0)
			u = &r->runs[i];
	r->runs_dirty = true;
	if (!u) {
		if (r->n_runs == MAX_MACHINES)
			return wall_ms;   /* beyond the table: every message its own run */
		u = &r->runs[r->n_runs++];
		memset(u, 0, sizeof *u);
		snprintf(u->machine, sizeof u->machine, "%s", machine);
		u->run_id = wall_ms;
		for (int k = 0; k < GW_TOPIC_COUNT; k++)
			u->last[k] = -1;
	} else if (u->last[kind] >= 0 && seq <= u->last[kind] && !u->fresh[kind]) {
		u->run_id = wall_ms > u->run_id ? wall_ms : u->run_id + 1;
		for (int k = 0; k < GW_TOPIC_COUNT; k++)
			u->fresh[k] = k != (int)kind && u->last[k] >= 0;
	} else if (u->last[kind] >= 0 && seq > u->last[kind] + 1 && !u->fresh[kind]) {
		pthread_mutex_lock(&b->lock);
		b->lost_upstream += (uint64_t)(seq - u->last[kind] - 1);
		pthread_mutex_unlock(&b->lock);
	}
	u->fresh[kind] = false;
	u->last[kind] = seq;
	return u->run_id;
}

int gw_bridge_recv_open(struct gw_bridge *b, const char *const *endpoints, size_t n,
			const char *server_key, const char *client_key,
			struct gw_bridge_recv **out)
{
	struct gw_bridge_recv *r = calloc(1, sizeof *r);
	int ivl = 100, ivl_max = 2000, hb = 1000, hb_timeout = 3000, zero = 0, st;
	const int hwm = b->cfg->bridge.hwm;

	*out = NULL;
	if (!r)
		return GW_EXIT_FAILURE;
	r->runs = calloc(MAX_MACHINES, sizeof *r->runs);
	r->buf_size = GW_SPOOL_RECORD_MAX;
	r->buf = malloc(r->buf_size);
	if (!r->runs || !r->buf) {
		gw_bridge_recv_close(r);
		return GW_EXIT_FAILURE;
	}
	snprintf(r->runs_path, sizeof r->runs_path, "%s/runs", b->state_dir);
	load_runs(r);
	r->ctx = zmq_ctx_new();
	r->sub = zmq_socket(r->ctx, ZMQ_SUB);
	zmq_setsockopt(r->sub, ZMQ_RCVHWM, &hwm, sizeof hwm);
	zmq_setsockopt(r->sub, ZMQ_RECONNECT_IVL, &ivl, sizeof ivl);
	zmq_setsockopt(r->sub, ZMQ_RECONNECT_IVL_MAX, &ivl_max, sizeof ivl_max);
	zmq_setsockopt(r->sub, ZMQ_HEARTBEAT_IVL, &hb, sizeof hb);
	zmq_setsockopt(r->sub, ZMQ_HEARTBEAT_TIMEOUT, &hb_timeout, sizeof hb_timeout);
	zmq_setsockopt(r->sub, ZMQ_LINGER, &zero, sizeof zero);
	zmq_setsockopt(r->sub, ZMQ_SUBSCRIBE, "", 0);
	st = gw_cli_curve_client(r->sub, server_key, client_key, GW_BRIDGE_WHO);
	if (st) {
		gw_bridge_recv_close(r);
		return st;
	}
	r->curve = server_key != NULL;
	r->mon = gw_cli_handshake_monitor(r->ctx, r->sub);
	for (size_t i = 0; i < n; i++)
		if (zmq_connect(r->sub, endpoints[i]) < 0) {
			fprintf(stderr, "%s: cannot connect to '%s': %s\n", GW_BRIDGE_WHO, endpoints[i],
				zmq_strerror(errno));
			gw_bridge_recv_close(r);
			return GW_EXIT_USAGE;
		}
	*out = r;
	return GW_EXIT_OK;
}

void gw_bridge_recv_close(struct gw_bridge_recv *r)
{
	if (!r)
		return;
	save_runs(r);
	if (r->mon)
		zmq_close(r->mon);
	if (r->sub)
		zmq_close(r->sub);
	if (r->ctx)
		zmq_ctx_term(r->ctx);
	free(r->runs);
	free(r->buf);
	free(r);
}

static void drain_parts(void *sub)
{
	int more = 0;
	size_t sz = sizeof more;

	while (zmq_getsockopt(sub, ZMQ_RCVMORE, &more, &sz) == 0 && more) {
		zmq_msg_t m;

		zmq_msg_init(&m);
		zmq_msg_recv(&m, sub, 0);
		zmq_msg_close(&m);
	}
}

static void invalid(struct gw_bridge *b, const char *what, const char *topic)
{
	pthread_mutex_lock(&b->lock);
	const uint64_t n = ++b->invalid;

	pthread_mutex_unlock(&b->lock);
	/* the first ones, then one in a thousand: a stranger's stream must not fill the journal */
	if (n <= 10 || n % 1000 == 0)
		gw_bridge_log("%s: %s (%llu invalid messages so far)", topic, what,
			      (unsigned long long)n);
}

/* One message off the socket into the spool. */
static void take(struct gw_bridge *b, struct gw_bridge_recv *r)
{
	char topic[128];
	zmq_msg_t body;
	json_error_t jerr;
	int more = 0;
	size_t more_size = sizeof more, mlen;
	const char *machine;
	struct gw_bridge_rec rec = { 0 };
	const int n = zmq_recv(r->sub, topic, sizeof topic - 1, ZMQ_DONTWAIT);

	if (n < 0)
		return;
	topic[n < (int)sizeof topic - 1 ? n : (int)sizeof topic - 1] = '\0';
	zmq_getsockopt(r->sub, ZMQ_RCVMORE, &more, &more_size);
	if (!more) {
		invalid(b, "a message without its JSON part", topic);
		return;
	}
	zmq_msg_init(&body);
	if (zmq_msg_recv(&body, r->sub, 0) < 0) {
		zmq_msg_close(&body);
		return;
	}
	drain_parts(r->sub);
	if (gw_topic_parse(topic, strlen(topic), &rec.kind, &machine, &mlen) < 0 ||
	    !gw_machine_name_ok(machine, mlen)) {
		invalid(b, "not a topic of gearwatchd", topic);
		goto out;
	}
	memcpy(rec.machine, machine, mlen);
	rec.machine[mlen] = '\0';

	json_t *m = json_loadb(zmq_msg_data(&body), zmq_msg_size(&body), 0, &jerr);
	json_t *seq = json_object_get(m, "seq"), *t = json_object_get(m, "time_ms"),
	       *w = json_object_get(m, "wall_time_ms");

	if (!json_is_object(m) || !json_is_integer(seq) || !json_is_integer(w)) {
		char why[256];

		if (!m)
			snprintf(why, sizeof why, "invalid JSON at offset %d: %s", jerr.position,
				 jerr.text);
		else
			snprintf(why, sizeof why, "a message without an integer seq and wall_time_ms");
		invalid(b, why, topic);
		json_decref(m);
		goto out;
	}
	rec.seq = json_integer_value(seq);
	rec.time_ms = json_is_integer(t) ? json_integer_value(t) :
		      json_is_real(t) ? (int64_t)json_real_value(t) : json_integer_value(w);
	rec.final = rec.kind == GW_TOPIC_STATUS && json_is_true(json_object_get(m, "final"));
	rec.run_id = run_of(b, r, rec.machine, rec.kind, rec.seq, json_integer_value(w));
	json_decref(m);
	rec.json = zmq_msg_data(&body);
	rec.json_len = zmq_msg_size(&body);

	const long len = gw_bridge_rec_encode(&rec, r->buf, r->buf_size);
	char err[GW_ERR_MAX];

	if (len < 0) {
		invalid(b, "a message larger than a spool record", topic);
		goto out;
	}
	if (gw_spool_append(b->spool, gw_bridge_class(rec.kind), r->buf, (size_t)len, NULL,
			    err) < 0) {
		pthread_mutex_lock(&b->lock);
		const uint64_t e = ++b->spool_errors;

		snprintf(b->spool_error, sizeof b->spool_error, "%s", err);
		pthread_mutex_unlock(&b->lock);
		if (e <= 10 || e % 1000 == 0)
			gw_bridge_log("%s (%llu messages not spooled)", err, (unsigned long long)e);
		goto out;
	}
	pthread_mutex_lock(&b->lock);
	b->received[rec.kind]++;
	pthread_mutex_unlock(&b->lock);
out:
	zmq_msg_close(&body);
}

void *gw_bridge_recv_thread(void *arg)
{
	struct gw_bridge *b = arg;
	struct gw_bridge_recv *r = b->recv;
	double next_save = gw_bridge_now_s() + 1;
	bool warned = false;

	while (!atomic_load(&b->stop)) {
		zmq_pollitem_t items[2] = { { r->sub, 0, ZMQ_POLLIN, 0 }, { r->mon, 0, ZMQ_POLLIN, 0 } };
		const int n = zmq_poll(items, r->mon ? 2 : 1, 200);
		bool got = false;

		if (n > 0 && r->mon && items[1].revents) {
			char why[512];
			const int failed = gw_cli_handshake_failed(r->mon, r->curve, why, sizeof why);

			if (failed == 2 || (failed == 1 && !warned))
				gw_bridge_log("%s", why);
			warned = warned || failed == 1;
		}
		/* a burst at a time, then wake the sinks once */
		for (int i = 0; n > 0 && items[0].revents && i < 1000; i++) {
			int ev = 0;
			size_t sz = sizeof ev;

			take(b, r);
			got = true;
			if (zmq_getsockopt(r->sub, ZMQ_EVENTS, &ev, &sz) < 0 || !(ev & ZMQ_POLLIN))
				break;
		}
		if (got)
			for (int s = 0; s < GW_BRIDGE_SINKS; s++) {
				const uint64_t one = 1;

				if (b->wake[s] >= 0 && write(b->wake[s], &one, sizeof one) < 0) {
					/* the counter is full: the sink is awake anyway */
				}
			}
		if (gw_bridge_now_s() >= next_save) {
			save_runs(r);
			next_save = gw_bridge_now_s() + 1;
		}
	}
	save_runs(r);
	return NULL;
}
