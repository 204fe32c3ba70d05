/* gearwatch bridge: gearwatchd's ZeroMQ messages into an MQTT broker and a PostgreSQL
 * historian, through a spool on disk (io/spool.h) so that nothing is lost while either is
 * unreachable or the bridge restarts (docs/fleet.md).
 *
 * Threads: the receiver (bridge_recv.c) drains the SUB socket as fast as it comes (the
 * daemon never waits for the bridge) and appends every message to the spool; one sink
 * thread per destination (bridge_mqtt.c, bridge_pg.c) reads the spool with its own cursor and
 * commits what its destination acknowledged; the main thread (cmd_bridge.c) handles signals,
 * flushes the spool and writes the status once a second.
 *
 * A spool record: a 28-byte header, the machine name, the daemon's JSON unchanged:
 *   u8 version (1), u8 kind (enum gw_topic), u8 machine length, u8 flags (bit 0: a final
 *   status), i64 run id, i64 seq, i64 time_ms (the measurement's time_ms when the message
 *   has one, else its wall_time_ms), all little-endian; then the machine, then the JSON. */
#ifndef GW_TOOLS_BRIDGE_H
#define GW_TOOLS_BRIDGE_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include "base/err.h"
#include "conf/config.h"
#include "io/spool.h"
#include "net/protocol.h"

#define GW_BRIDGE_WHO "gearwatch bridge"
#define GW_BRIDGE_REC_HDR 28
#define GW_BRIDGE_MAX_ENDPOINTS 16

/* The spool's readers, in this order. */
enum { GW_BRIDGE_MQTT, GW_BRIDGE_PG, GW_BRIDGE_SINKS };

struct gw_bridge_rec {
	enum gw_topic kind;
	bool final;
	int64_t run_id, seq, time_ms;
	char machine[GW_MACHINE_NAME_MAX + 1];
	const char *json;            /* points into the record */
	size_t json_len;
};

/* Encode into out (size bytes): the length, or -ENOBUFS. */
long gw_bridge_rec_encode(const struct gw_bridge_rec *r, uint8_t *out, size_t size);
/* Decode len bytes: 0, or -EINVAL for what is not a record of this version. */
int gw_bridge_rec_decode(const uint8_t *in, size_t len, struct gw_bridge_rec *r);

/* The drop class of a kind: status first, then levels, features, alarms last. */
unsigned gw_bridge_class(enum gw_topic kind);

/* A sink's figures, for the status (guarded by struct gw_bridge's lock). */
struct gw_bridge_sink_stats {
	bool enabled, connected;
	uint64_t reconnects, failures;
	double backoff_s;            /* until the next attempt, when not connected */
	uint64_t delivered[GW_TOPIC_COUNT];
	uint64_t rows;               /* PostgreSQL: rows inserted (conflicts not counted) */
	char last_error[256];
	char detail[64];             /* MQTT: the protocol in use */
};

struct gw_bridge {
	const struct gw_config *cfg;
	struct gw_spool *spool;
	int reader[GW_BRIDGE_SINKS]; /* the sink's spool reader, -1 when it is not configured */
	char site[64], client_id[128], prefix[128];
	char state_dir[4096];
	atomic_bool stop;
	int wake[GW_BRIDGE_SINKS];   /* eventfds: the receiver appended */
	bool verbose;
	double started_s;
	struct gw_bridge_recv *recv;

	pthread_mutex_t lock;        /* everything below */
	uint64_t received[GW_TOPIC_COUNT], invalid, lost_upstream, spool_errors;
	struct gw_bridge_sink_stats sink[GW_BRIDGE_SINKS];
	char spool_error[GW_ERR_MAX];
};

/* A monotonic clock in seconds, and the wall clock in ms. */
double gw_bridge_now_s(void);
int64_t gw_bridge_wall_ms(void);

/* The next delay of an exponential backoff from 1 s to 60 s: *backoff doubled (1 at first),
 * the delay within +-20 % of it, so that a fleet of bridges does not reconnect in step. */
double gw_bridge_backoff(double *backoff);

/* Log one line on stderr, "gearwatch bridge: ..." (the journal under systemd). */
__attribute__((format(printf, 1, 2))) void gw_bridge_log(const char *fmt, ...);

/* The bridge's status as JSON (a jansson object, to be decref'd). */
struct json_t;
struct json_t *gw_bridge_status_json(struct gw_bridge *b);

/* The threads (arg: struct gw_bridge *). */
void *gw_bridge_recv_thread(void *arg);
void *gw_bridge_mqtt_thread(void *arg);
void *gw_bridge_pg_thread(void *arg);

/* Receiver set-up done before the threads start, so that a bad endpoint or key is an error of
 * the command: the SUB socket connected to every endpoint. 0 or an exit status (printed). */
struct gw_bridge_recv;
int gw_bridge_recv_open(struct gw_bridge *b, const char *const *endpoints, size_t n,
			const char *server_key, const char *client_key,
			struct gw_bridge_recv **out);
void gw_bridge_recv_close(struct gw_bridge_recv *r);

/* Create the historian's tables ([postgres] conninfo). 0 or an exit status (printed). */
int gw_bridge_pg_init_db(const struct gw_config *cfg);

/* MQTT: check the configuration's files before starting (password, TLS). 0 or exit status. */
int gw_bridge_mqtt_check(const struct gw_config *cfg);

#endif
