/* gearwatch web: the HTTP server (libmicrohttpd, as systemd-journal-gatewayd uses it).
 *
 * One internal polling thread serves every connection; what a client can cost is bounded by
 * libmicrohttpd's options: connections in all and per address, an idle timeout, the memory
 * of a connection (which bounds the request line and headers), and a bounded number of
 * /events streams, which are suspended while they have nothing to send and resumed by the
 * live thread (web_live.c). A request target is parsed by net/webreq.h from the bytes the
 * client sent, before libmicrohttpd's own decoding, and anything it refuses is a 400; a file
 * is served only from the asset directory (or Debian's dygraphs under /js/) after the real
 * path of what it names is found inside it. Every answer carries the security headers. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <microhttpd.h>
#include <netdb.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "base/clock.h"
#include "net/ctlclient.h"
#include "net/webreq.h"
#include "web.h"

#define MEMORY_PER_CONNECTION (32 * 1024) /* request line + headers + buffers */
#define MAX_BODY 4096                     /* POST /api/ack needs none */
#define ACK_TIMEOUT_MS 2000
#define ACK_ATTEMPTS 4
#define LOG_BURST 5                       /* libmicrohttpd's messages per LOG_WINDOW_S */
#define LOG_WINDOW_S 10

/* Content-Security-Policy: scripts and style sheets from this server only (no inline script,
 * no eval, no <style> element), no frames, no plugins, no form posts elsewhere; the live
 * stream and the API are same-origin. Style attributes are allowed: dygraphs writes its
 * legend as markup with style attributes, and they cannot run code. */
static const char csp[] = "default-src 'none'; script-src 'self'; style-src 'self'; "
			  "style-src-attr 'unsafe-inline'; "
			  "img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'; "
			  "base-uri 'none'; form-action 'none'";

struct sse {
	struct server *s;
	struct MHD_Connection *c;
	uint64_t seq;
	size_t off;
	bool greeted, suspended;
	struct sse *prev, *next;
};

struct server {
	const struct gw_web_opts *o;
	struct MHD_Daemon *d;
	struct gw_web_live *live;
	struct gw_web_api *api;
	char assets[PATH_MAX], js[PATH_MAX]; /* real paths */
	bool tls;

	pthread_mutex_t mu;                  /* the /events clients */
	struct sse *clients;
	int n_clients;
	bool stopping;

	time_t log_window;
	int log_count;
};

/* Per request, from the URI callback on: the target as sent, and the body seen so far. */
struct request {
	bool seen, too_long;
	size_t body;
	char target[GW_WEBREQ_TARGET_MAX + 1];
};

int64_t gw_web_now_ms(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

char *gw_web_error_body(const char *msg, const char *param)
{
	json_t *o = json_pack("{s:s}", "error", msg);
	char *body;

	if (o && param && param[0])
		json_object_set_new(o, "parameter", json_string(param));
	body = o ? json_dumps(o, JSON_COMPACT) : NULL;
	json_decref(o);
	return body ? body : strdup("{\"error\":\"out of memory\"}");
}

static void add_security_headers(const struct server *s, struct MHD_Response *r)
{
	MHD_add_response_header(r, "Content-Security-Policy", csp);
	MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
	MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
	MHD_add_response_header(r, "X-Frame-Options", "DENY");
	MHD_add_response_header(r, "Cross-Origin-Opener-Policy", "same-origin");
	MHD_add_response_header(r, "Cross-Origin-Resource-Policy", "same-origin");
	if (s->tls)
		MHD_add_response_header(r, "Strict-Transport-Security", "max-age=31536000");
}

static enum MHD_Result queue(struct server *s, struct MHD_Connection *c, unsigned status,
			     struct MHD_Response *r, const char *type, const char *cache)
{
	enum MHD_Result ret;

	if (!r)
		return MHD_NO;
	add_security_headers(s, r);
	if (type)
		MHD_add_response_header(r, "Content-Type", type);
	MHD_add_response_header(r, "Cache-Control", cache);
	ret = MHD_queue_response(c, status, r);
	MHD_destroy_response(r);
	return ret;
}

/* A JSON body (malloc'd, taken over). */
static enum MHD_Result reply_json(struct server *s, struct MHD_Connection *c, unsigned status,
				  char *body)
{
	struct MHD_Response *r;

	if (!body)
		body = strdup("{\"error\":\"out of memory\"}");
	if (!body)
		return MHD_NO;
	r = MHD_create_response_from_buffer(strlen(body), body, MHD_RESPMEM_MUST_FREE);
	if (!r)
		free(body);
	return queue(s, c, status, r, "application/json; charset=utf-8", "no-store");
}

static enum MHD_Result reply_error(struct server *s, struct MHD_Connection *c, unsigned status,
				   const char *param, const char *fmt, ...)
	__attribute__((format(printf, 5, 6)));

static enum MHD_Result reply_error(struct server *s, struct MHD_Connection *c, unsigned status,
				   const char *param, const char *fmt, ...)
{
	char msg[GW_ERR_MAX + 64];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	return reply_json(s, c, status, gw_web_error_body(msg, param));
}

static const char *content_type(const char *file)
{
	static const struct { const char *ext, *type; } types[] = {
		{ ".html", "text/html; charset=utf-8" }, { ".js", "text/javascript; charset=utf-8" },
		{ ".css", "text/css; charset=utf-8" },  { ".json", "application/json" },
		{ ".map", "application/json" },         { ".png", "image/png" },
		{ ".svg", "image/svg+xml" },            { ".ico", "image/x-icon" },
		{ ".txt", "text/plain; charset=utf-8" }, { ".wav", "audio/wav" },
	};
	const char *dot = strrchr(file, '.');

	for (size_t i = 0; dot && i < sizeof types / sizeof types[0]; i++)
		if (strcmp(dot, types[i].ext) == 0)
			return types[i].type;
	return "application/octet-stream";
}

/* Open root/rel when its real path is inside root (no symlink out, no "..") and it is a
 * regular file: the descriptor and its size, or -1. */
static int open_inside(const char *root, const char *rel, off_t *size)
{
	char path[PATH_MAX + 256], real[PATH_MAX];
	const size_t rlen = strlen(root);
	struct stat st;
	int fd;

	if ((size_t)snprintf(path, sizeof path, "%s/%s", root, rel) >= sizeof path)
		return -1;
	if (!realpath(path, real) || strncmp(real, root, rlen) != 0 || real[rlen] != '/')
		return -1;
	fd = open(real, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
	if (fd < 0)
		return -1;
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		close(fd);
		return -1;
	}
	*size = st.st_size;
	return fd;
}

static enum MHD_Result serve_file(struct server *s, struct MHD_Connection *c, const char *root,
				  const char *rel, const char *type, const char *cache,
				  const char *attachment)
{
	struct MHD_Response *r;
	off_t size;
	const int fd = root[0] ? open_inside(root, rel, &size) : -1;

	if (fd < 0)
		return reply_error(s, c, MHD_HTTP_NOT_FOUND, "", "no such file: /%s", rel);
	r = MHD_create_response_from_fd((uint64_t)size, fd);
	if (!r) {
		close(fd);
		return MHD_NO;
	}
	if (attachment) {
		char cd[128];

		snprintf(cd, sizeof cd, "attachment; filename=\"%s\"", attachment);
		MHD_add_response_header(r, "Content-Disposition", cd);
	}
	return queue(s, c, MHD_HTTP_OK, r, type ? type : content_type(rel), cache);
}

/* --- /events ------------------------------------------------------------------------- */

static ssize_t sse_read(void *cls, uint64_t pos, char *buf, size_t max)
{
	static const char greeting[] = "retry: 3000\n: gearwatch live stream\n\n";
	struct sse *e = cls;
	struct server *s = e->s;
	size_t n;

	(void)pos;
	if (!e->greeted && max >= sizeof greeting) {
		e->greeted = true;
		memcpy(buf, greeting, sizeof greeting - 1);
		return (ssize_t)(sizeof greeting - 1);
	}
	pthread_mutex_lock(&s->mu);
	if (s->stopping) {
		pthread_mutex_unlock(&s->mu);
		return MHD_CONTENT_READER_END_OF_STREAM;
	}
	n = gw_web_live_read(s->live, &e->seq, &e->off, buf, max);
	if (n == 0) {
		/* the check and the suspension under the lock the waking thread takes: an event
		 * queued in between finds this client suspended and resumes it */
		MHD_suspend_connection(e->c);
		e->suspended = true;
	}
	pthread_mutex_unlock(&s->mu);
	return (ssize_t)n;
}

static void sse_free(void *cls)
{
	struct sse *e = cls;
	struct server *s = e->s;

	pthread_mutex_lock(&s->mu);
	if (e->prev)
		e->prev->next = e->next;
	else
		s->clients = e->next;
	if (e->next)
		e->next->prev = e->prev;
	s->n_clients--;
	pthread_mutex_unlock(&s->mu);
	free(e);
}

/* Called by the live thread after every event. */
static void wake_all(void *user)
{
	struct server *s = user;

	pthread_mutex_lock(&s->mu);
	for (struct sse *e = s->clients; e; e = e->next)
		if (e->suspended) {
			e->suspended = false;
			MHD_resume_connection(e->c);
		}
	pthread_mutex_unlock(&s->mu);
}

static enum MHD_Result serve_events(struct server *s, struct MHD_Connection *c)
{
	struct MHD_Response *r;
	struct sse *e;

	if (!s->live)
		return reply_error(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, "",
				   "no live stream: this server was started without one");
	pthread_mutex_lock(&s->mu);
	if (s->n_clients >= s->o->max_clients) {
		char msg[128], *body;

		pthread_mutex_unlock(&s->mu);
		snprintf(msg, sizeof msg, "%d live clients already ([web] max_clients); try again "
			 "later", s->o->max_clients);
		body = gw_web_error_body(msg, "");
		r = MHD_create_response_from_buffer(strlen(body), body, MHD_RESPMEM_MUST_FREE);
		if (!r) {
			free(body);
			return MHD_NO;
		}
		/* EventSource reconnects by itself after its retry time: it will get a place */
		MHD_add_response_header(r, "Retry-After", "10");
		return queue(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, r,
			     "application/json; charset=utf-8", "no-store");
	}
	e = calloc(1, sizeof *e);
	if (!e) {
		pthread_mutex_unlock(&s->mu);
		return MHD_NO;
	}
	e->s = s;
	e->c = c;
	e->seq = gw_web_live_head(s->live);
	e->next = s->clients;
	if (s->clients)
		s->clients->prev = e;
	s->clients = e;
	s->n_clients++;
	pthread_mutex_unlock(&s->mu);
	r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16384, sse_read, e, sse_free);
	if (!r) {
		sse_free(e);
		return MHD_NO;
	}
	MHD_add_response_header(r, "X-Accel-Buffering", "no");
	return queue(s, c, MHD_HTTP_OK, r, "text/event-stream; charset=utf-8", "no-store");
}

/* --- POST /api/ack --------------------------------------------------------------------- */

static enum MHD_Result serve_ack(struct server *s, struct MHD_Connection *c)
{
	const char *auth;
	char reply[16384], err[GW_ERR_MAX], *nl;
	struct MHD_Response *r;
	json_t *j;
	bool ok;

	if (!s->o->token)
		return reply_error(s, c, MHD_HTTP_FORBIDDEN, "",
				   "read-only: this server has no [web] token_file, so the page "
				   "cannot acknowledge");
	auth = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
	if (!gw_webreq_bearer_ok(auth, s->o->token, s->o->token_len)) {
		char *body = gw_web_error_body(auth ? "the token is not the one of [web] token_file"
						    : "acknowledge needs the token: "
						      "Authorization: Bearer TOKEN", "");

		r = MHD_create_response_from_buffer(strlen(body), body, MHD_RESPMEM_MUST_FREE);
		if (!r) {
			free(body);
			return MHD_NO;
		}
		MHD_add_response_header(r, MHD_HTTP_HEADER_WWW_AUTHENTICATE,
					"Bearer realm=\"gearwatch\"");
		return queue(s, c, MHD_HTTP_UNAUTHORIZED, r, "application/json; charset=utf-8",
			     "no-store");
	}
	if (gw_ctl_request(s->o->control_path, "ack\n", ACK_TIMEOUT_MS, ACK_ATTEMPTS, reply,
			   sizeof reply, err) < 0)
		return reply_error(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, "", "gearwatchd: %s", err);
	nl = strchr(reply, '\n');
	if (nl)
		*nl = '\0';
	j = json_loads(reply, 0, NULL);
	ok = json_is_true(json_object_get(j, "ok"));
	json_decref(j);
	if (!j)
		return reply_error(s, c, MHD_HTTP_BAD_GATEWAY, "", "gearwatchd answered no JSON");
	/* the daemon's own reply: what was acknowledged, or why not */
	return reply_json(s, c, ok ? MHD_HTTP_OK : MHD_HTTP_CONFLICT, strdup(reply));
}

/* --- routing ---------------------------------------------------------------------------- */

static bool is_get(const char *method)
{
	return strcmp(method, MHD_HTTP_METHOD_GET) == 0 || strcmp(method, MHD_HTTP_METHOD_HEAD) == 0;
}

static enum MHD_Result method_not_allowed(struct server *s, struct MHD_Connection *c,
					  const char *allow, const char *path)
{
	char *body = gw_web_error_body("method not allowed", "");
	struct MHD_Response *r = MHD_create_response_from_buffer(strlen(body), body,
								 MHD_RESPMEM_MUST_FREE);

	(void)path;
	if (!r) {
		free(body);
		return MHD_NO;
	}
	MHD_add_response_header(r, "Allow", allow);
	return queue(s, c, MHD_HTTP_METHOD_NOT_ALLOWED, r, "application/json; charset=utf-8",
		     "no-store");
}

static enum MHD_Result route(struct server *s, struct MHD_Connection *c, const char *method,
			     const struct gw_webreq *q)
{
	static const char captures[] = "/api/captures/";
	const char *path = q->path;
	char rel[GW_WEBREQ_PATH_MAX];

	if (strcmp(path, "/api/ack") == 0) {
		if (strcmp(method, MHD_HTTP_METHOD_POST) != 0)
			return method_not_allowed(s, c, "POST", path);
		return serve_ack(s, c);
	}
	if (!is_get(method))
		return method_not_allowed(s, c, "GET, HEAD", path);
	if (strcmp(path, "/events") == 0)
		return serve_events(s, c);
	if (strncmp(path, captures, sizeof captures - 1) == 0) {
		const char *name = path + sizeof captures - 1;

		if (!gw_webreq_capture_name_ok(name))
			return reply_error(s, c, MHD_HTTP_NOT_FOUND, "",
					   "no such capture: '%.80s'; expected a name that "
					   "/api/captures lists", name);
		return serve_file(s, c, s->o->state_dir, name,
				  strstr(name, ".json") ? "application/json" : "audio/wav",
				  "no-store", name);
	}
	if (strncmp(path, "/api/", 5) == 0) {
		struct gw_web_reply rep = { 0 };

		gw_web_api_get(s->api, path + 5, q, &rep);
		return reply_json(s, c, rep.status, rep.body);
	}
	if (strncmp(path, "/js/", 4) == 0) {
		if (gw_webreq_asset_path(path + 3, rel, sizeof rel) < 0)
			return reply_error(s, c, MHD_HTTP_NOT_FOUND, "", "no such file: %.80s", path);
		return serve_file(s, c, s->js, rel, NULL, "max-age=86400", NULL);
	}
	if (gw_webreq_asset_path(path, rel, sizeof rel) < 0)
		return reply_error(s, c, MHD_HTTP_NOT_FOUND, "", "no such file: %.80s", path);
	return serve_file(s, c, s->assets, rel, NULL, "no-cache", NULL);
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
				  const char *method, const char *version,
				  const char *upload_data, size_t *upload_data_size,
				  void **req_cls)
{
	struct server *s = cls;
	struct request *rq = *req_cls;
	struct gw_webreq q;
	struct gw_webreq_err e = { 0 };

	(void)url;
	(void)version;
	(void)upload_data;
	if (!rq)
		return MHD_NO;
	if (!rq->seen) {
		/* the headers are in; the body (if any) comes in the calls that follow */
		rq->seen = true;
		return MHD_YES;
	}
	if (*upload_data_size) {
		rq->body += *upload_data_size;
		*upload_data_size = 0;
		return MHD_YES;
	}
	if (rq->body > MAX_BODY)
		return reply_error(s, c, MHD_HTTP_CONTENT_TOO_LARGE, "",
				   "a request body of %zu bytes; expected at most %d", rq->body,
				   MAX_BODY);
	if (rq->too_long)
		return reply_error(s, c, MHD_HTTP_URI_TOO_LONG, "",
				   "the request target is longer than %d bytes",
				   GW_WEBREQ_TARGET_MAX);
	if (gw_webreq_parse(rq->target, strlen(rq->target), &q, &e) < 0)
		return reply_error(s, c, MHD_HTTP_BAD_REQUEST, e.param, "%s", e.msg);
	return route(s, c, method, &q);
}

/* The target as the client sent it, before libmicrohttpd decodes it. */
static void *on_uri(void *cls, const char *uri, struct MHD_Connection *c)
{
	struct request *rq = calloc(1, sizeof *rq);
	const size_t n = strlen(uri);

	(void)cls;
	(void)c;
	if (!rq)
		return NULL;
	rq->too_long = n > GW_WEBREQ_TARGET_MAX;
	if (!rq->too_long)
		memcpy(rq->target, uri, n + 1);
	return rq;
}

static void on_completed(void *cls, struct MHD_Connection *c, void **req_cls,
			 enum MHD_RequestTerminationCode toe)
{
	(void)cls;
	(void)c;
	(void)toe;
	free(*req_cls);
	*req_cls = NULL;
}

/* libmicrohttpd's own messages (a refused connection, a TLS handshake that failed), at most
 * LOG_BURST per LOG_WINDOW_S: a flood must not flood the journal. */
__attribute__((format(printf, 2, 0)))
static void on_log(void *cls, const char *fmt, va_list ap)
{
	struct server *s = cls;
	const time_t now = time(NULL);
	char line[512];
	size_t n;

	if (now - s->log_window >= LOG_WINDOW_S) {
		if (s->log_count > LOG_BURST)
			fprintf(stderr, "gearwatch web: %d more messages of libmicrohttpd in %d s\n",
				s->log_count - LOG_BURST, LOG_WINDOW_S);
		s->log_window = now;
		s->log_count = 0;
	}
	if (++s->log_count > LOG_BURST)
		return;
	vsnprintf(line, sizeof line, fmt, ap);
	n = strlen(line);
	while (n && line[n - 1] == '\n')
		line[--n] = '\0';
	fprintf(stderr, "gearwatch web: libmicrohttpd: %s\n", line);
}

static int resolve(const char *listen, struct sockaddr_storage *sa, bool *v6, char err[GW_ERR_MAX])
{
	struct addrinfo hints = { .ai_socktype = SOCK_STREAM, .ai_flags = AI_NUMERICSERV }, *res;
	struct gw_webreq_err e = { 0 };
	char host[256], port_s[8];
	unsigned port;
	int r;

	if (gw_webreq_listen_parse(listen, host, sizeof host, &port, v6, &e) < 0) {
		gw_errf(err, "listen: %s", e.msg);
		return -EINVAL;
	}
	hints.ai_family = *v6 ? AF_INET6 : AF_UNSPEC;
	snprintf(port_s, sizeof port_s, "%u", port);
	r = getaddrinfo(host, port_s, &hints, &res);
	if (r) {
		gw_errf(err, "listen %s: %s", listen, gai_strerror(r));
		return -EINVAL;
	}
	memcpy(sa, res->ai_addr, res->ai_addrlen);
	*v6 = res->ai_family == AF_INET6;
	freeaddrinfo(res);
	return 0;
}

static void write_ready(const char *file, unsigned port)
{
	char tmp[PATH_MAX];
	FILE *f;

	if (!file)
		return;
	snprintf(tmp, sizeof tmp, "%s.tmp", file);
	f = fopen(tmp, "w");
	if (!f)
		return;
	fprintf(f, "%u\n", port);
	if (fclose(f) == 0)
		rename(tmp, file);
}

int gw_web_run(const struct gw_web_opts *o, volatile int *stop, char err[GW_ERR_MAX])
{
	struct server s = { .o = o };
	struct sockaddr_storage sa;
	unsigned flags = MHD_USE_AUTO_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG;
	const union MHD_DaemonInfo *info;
	bool v6;
	int r = 0;

	pthread_mutex_init(&s.mu, NULL);
	if (!realpath(o->assets, s.assets)) {
		gw_errf(err, "assets %s: %s", o->assets, strerror(errno));
		r = -errno;
		goto out;
	}
	/* without Debian's dygraphs the page says so itself; everything else still works */
	if (!realpath(o->js_dir, s.js))
		s.js[0] = '\0';
	r = resolve(o->listen, &sa, &v6, err);
	if (r < 0)
		goto out;
	if (o->endpoint) {
		if (gw_web_live_start(o->endpoint, o->server_key, o->client_key, wake_all, &s,
				      &s.live) != 0) {
			gw_errf(err, "the live stream could not be set up");
			r = -EINVAL;
			goto out;
		}
	}
	r = gw_web_api_new(o, s.live, &s.api, err);
	if (r < 0)
		goto out;
	if (v6)
		flags |= MHD_USE_IPv6;
	s.tls = o->cert_pem && o->key_pem;
	if (s.tls)
		flags |= MHD_USE_TLS;
	s.d = MHD_start_daemon(
		flags, 0, NULL, NULL, on_request, &s,
		MHD_OPTION_EXTERNAL_LOGGER, on_log, &s,
		MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&sa,
		MHD_OPTION_CONNECTION_LIMIT, (unsigned)o->max_connections,
		MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)o->max_per_ip,
		MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)o->timeout_s,
		MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)MEMORY_PER_CONNECTION,
		MHD_OPTION_LISTEN_BACKLOG_SIZE, 64u,
		MHD_OPTION_URI_LOG_CALLBACK, on_uri, &s,
		MHD_OPTION_NOTIFY_COMPLETED, on_completed, &s,
		s.tls ? MHD_OPTION_HTTPS_MEM_CERT : MHD_OPTION_END, o->cert_pem,
		MHD_OPTION_HTTPS_MEM_KEY, o->key_pem,
		MHD_OPTION_HTTPS_PRIORITIES, "NORMAL:-VERS-ALL:+VERS-TLS1.3:+VERS-TLS1.2",
		MHD_OPTION_END);
	if (!s.d) {
		gw_errf(err, "cannot listen on %s (taken, not an address of this host, or the "
			"certificate and key refused)", o->listen);
		r = -EADDRNOTAVAIL;
		goto out;
	}
	info = MHD_get_daemon_info(s.d, MHD_DAEMON_INFO_BIND_PORT);
	fprintf(stderr, "gearwatch web: serving %s://%s/ (history %s; live from %s; %s)\n",
		s.tls ? "https" : "http", o->listen, o->db_path,
		o->endpoint ? o->endpoint : "nowhere",
		o->token ? "acknowledge with the token" : "read-only");
	write_ready(o->ready_file, info ? info->port : 0);
	while (!*stop) {
		struct timespec ts = { 0, 200 * 1000 * 1000 };

		nanosleep(&ts, NULL);
	}
out:
	if (s.d) {
		/* suspended streams end first: libmicrohttpd stops only what it can reach */
		pthread_mutex_lock(&s.mu);
		s.stopping = true;
		pthread_mutex_unlock(&s.mu);
		wake_all(&s);
		MHD_stop_daemon(s.d);
	}
	gw_web_live_stop(s.live);
	gw_web_api_free(s.api);
	pthread_mutex_destroy(&s.mu);
	return r;
}
