/* gearwatch web, the dashboard server: its parts and what they share.
 *
 *   cmd_web.c     options and configuration, then gw_web_run until SIGINT or SIGTERM
 *   web_server.c  libmicrohttpd: one internal polling thread serving every connection
 *                 (bounded: connections, per address, idle timeout, memory per connection),
 *                 routing, static assets, security headers, errors, /events, POST /api/ack
 *   web_api.c     the JSON API read from the history (common/io/history.h) and the live cache
 *   web_live.c    a thread subscribed to gearwatchd's publish port: the last status, alarm,
 *                 levels and features message per machine, and a ring of Server-Sent Events
 *
 * The history is opened read-only, on the server's thread only (no lock); the live cache is
 * shared between the two threads under its own mutex. */
#ifndef GW_TOOLS_WEB_H
#define GW_TOOLS_WEB_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"
#include "conf/config.h"

struct gw_web_live;
struct gw_history;

/* What gw_web_run serves, resolved by cmd_web.c. Strings are borrowed for the run. */
struct gw_web_opts {
	const struct gw_config *cfg;       /* the gearbox and analysis, [daemon] machine */
	const char *listen;                /* HOST:PORT or [IPV6]:PORT */
	const char *assets;                /* the page's directory */
	const char *js_dir;                /* served under /js/ (Debian's libjs-dygraphs) */
	const char *db_path;               /* the history */
	const char *state_dir;             /* captures */
	const char *control_path;          /* the daemon's control socket */
	const char *endpoint;              /* the daemon's publish port; NULL: no live stream */
	const char *server_key, *client_key; /* CURVE for it; both or neither */
	const char *token;                 /* acknowledge credential; NULL: read-only */
	size_t token_len;
	const char *cert_pem, *key_pem;    /* both: HTTPS */
	int max_clients, max_connections, max_per_ip, timeout_s;
	const char *ready_file;            /* written once listening (tests); may be NULL */
};

/* Serve until *stop becomes non-zero (polled every 200 ms). 0, or a negative errno with err
 * when the server cannot start (the address is taken, TLS refused ...). */
int gw_web_run(const struct gw_web_opts *o, volatile int *stop, char err[GW_ERR_MAX]);

/* --- web_live.c ------------------------------------------------------------------------ */

#define GW_WEB_LIVE_EVENTS 256         /* events kept for slow /events clients */

/* Subscribe to endpoint on a thread of its own (CURVE with both keys). wake(user) is called
 * from that thread after every event queued. 0 or an exit status with the message printed
 * (gw_cli_curve_client's). */
int gw_web_live_start(const char *endpoint, const char *server_key, const char *client_key,
		      void (*wake)(void *user), void *user, struct gw_web_live **out);
void gw_web_live_stop(struct gw_web_live *l);

/* Whether a status message arrived within the last 10 s. */
bool gw_web_live_connected(const struct gw_web_live *l);

/* A copy of the last message of kind ("status", "alarm", "levels", "features") of every
 * machine, as an object machine -> message with "time_ms" (when it arrived); NULL: none. */
json_t *gw_web_live_latest(struct gw_web_live *l, const char *kind);

/* The next bytes of the event stream for a client at *seq (event number) and *off (bytes of
 * it already sent) into buf: whole events when they fit, a part otherwise; a client left
 * behind by more than GW_WEB_LIVE_EVENTS gets an "event: lost" with the count first. Returns
 * the bytes written, 0 when the client is up to date. */
size_t gw_web_live_read(struct gw_web_live *l, uint64_t *seq, size_t *off, char *buf,
			size_t max);

/* The number of the next event (a new client starts there). */
uint64_t gw_web_live_head(struct gw_web_live *l);

/* Counters for /api/status: messages received, events dropped for slow clients, handshake
 * failures. */
void gw_web_live_counts(struct gw_web_live *l, uint64_t *received, uint64_t *lost_by_clients);

/* --- web_api.c ------------------------------------------------------------------------- */

/* One API answer: status and body (malloc'd JSON, the caller frees it). */
struct gw_web_reply {
	unsigned status;
	char *body;
};

struct gw_web_api;
struct gw_webreq;

int gw_web_api_new(const struct gw_web_opts *o, struct gw_web_live *live, struct gw_web_api **out,
		   char err[GW_ERR_MAX]);
void gw_web_api_free(struct gw_web_api *a);

/* GET /api/NAME (path without "/api/"): the reply, 404 for an unknown name, 400 with the
 * parameter for a bad one, 503 when the history cannot be read. */
void gw_web_api_get(struct gw_web_api *a, const char *name, const struct gw_webreq *r,
		    struct gw_web_reply *out);

/* A JSON body {"error": msg, "parameter": param (when not empty)}; never NULL. */
char *gw_web_error_body(const char *msg, const char *param);

/* Now, ms since 1970 (wall clock). */
int64_t gw_web_now_ms(void);

#endif
