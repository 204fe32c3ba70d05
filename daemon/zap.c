#define _GNU_SOURCE /* pthread_setname_np */
#include "zap.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <unistd.h>
#include <zmq.h>

#include "log.h"
#include "source.h" /* gw_now_ns */

#define ZAP_ENDPOINT "inproc://zeromq.zap.01"
#define MAX_FRAMES 8            /* a CURVE request has 7 */
#define LOG_BURST 5
#define LOG_INTERVAL_S 10.0

struct gw_zap {
	void *sock;
	int stop_fd;
	pthread_t thread;
	pthread_mutex_t lock;           /* list and counters */
	struct gw_zapauth_list *list;
	uint64_t allowed, refused;
	struct gw_zapauth_limit log_refused, log_allowed; /* the thread's only */
};

int gw_zap_cfg_load(const struct gw_publish_cfg *c, struct gw_zap_cfg *out, char err[GW_ERR_MAX])
{
	int r;

	memset(out, 0, sizeof *out);
	if (!c->curve_secret_key_file[0])
		return 0;
	if (!zmq_has("curve")) {
		int major, minor, patch;

		zmq_version(&major, &minor, &patch);
		snprintf(err, GW_ERR_MAX, "[publish] curve_secret_key_file: this libzmq (%d.%d.%d) "
			 "was built without CURVE security (zmq_has(\"curve\") is false); install "
			 "one built with libsodium or remove the curve_ keys", major, minor, patch);
		return -ENOTSUP;
	}
	r = gw_zapauth_load_keys(c->curve_secret_key_file, true, &out->server, err);
	if (r < 0)
		goto fail;
	r = gw_zapauth_list_load(c->curve_allowed_clients, &out->allowed, err);
	if (r < 0)
		goto fail;
	out->enabled = true;
	return 0;
fail:
	gw_zap_cfg_clear(out);
	return r;
}

void gw_zap_cfg_clear(struct gw_zap_cfg *c)
{
	gw_zapauth_list_free(c->allowed);
	memset(c, 0, sizeof *c);
}

static void log_decision(struct gw_zap *z, const struct gw_zapauth_reply *rep, const char *path)
{
	const bool ok = !strcmp(rep->status_code, "200");
	struct gw_zapauth_limit *rl = ok ? &z->log_allowed : &z->log_refused;
	uint64_t left_out;
	const bool allow = gw_zapauth_limit_allow(rl, (double)gw_now_ns() * 1e-9, &left_out);

	if (left_out)
		gw_log(LOG_NOTICE, "%llu further CURVE %s not logged",
		       (unsigned long long)left_out, ok ? "admissions" : "refusals");
	if (!allow)
		return;
	if (ok)
		gw_log(LOG_INFO, "CURVE client %s (%s) admitted from %s", rep->user_id,
		       rep->key_z85, rep->address[0] ? rep->address : "a local socket");
	else
		gw_log(LOG_WARNING, "CURVE client %s refused from %s: %s%s%s",
		       rep->key_z85[0] ? rep->key_z85 : "(no key)",
		       rep->address[0] ? rep->address : "a local socket", rep->status_text,
		       path[0] ? ", not in " : "", path);
}

/* One request: read its frames, decide, answer. */
static void serve(struct gw_zap *z)
{
	zmq_msg_t msg[MAX_FRAMES];
	struct gw_zapauth_frame f[MAX_FRAMES];
	struct gw_zapauth_reply rep;
	char path[4096];
	size_t n = 0;
	int more = 1;
	size_t more_size = sizeof more;

	while (more) {
		zmq_msg_t extra, *m = n < MAX_FRAMES ? &msg[n] : &extra;

		zmq_msg_init(m);
		if (zmq_msg_recv(m, z->sock, ZMQ_DONTWAIT) < 0) {
			zmq_msg_close(m);
			goto out;
		}
		/* frames past MAX_FRAMES are read and dropped: the request is malformed (500) */
		if (m == &extra)
			zmq_msg_close(m);
		else
			n++;
		if (zmq_getsockopt(z->sock, ZMQ_RCVMORE, &more, &more_size) < 0)
			more = 0;
	}
	for (size_t i = 0; i < n; i++) {
		f[i].data = zmq_msg_data(&msg[i]);
		f[i].size = zmq_msg_size(&msg[i]);
	}
	pthread_mutex_lock(&z->lock);
	gw_zapauth_decide(z->list, f, n, &rep);
	snprintf(path, sizeof path, "%s", gw_zapauth_list_path(z->list));
	if (rep.plaintext)
		; /* not a CURVE handshake: neither counted nor logged */
	else if (!strcmp(rep.status_code, "200"))
		z->allowed++;
	else
		z->refused++;
	pthread_mutex_unlock(&z->lock);
	if (!rep.plaintext)
		log_decision(z, &rep, path);
	/* a REP socket must answer before it can read the next request */
	zmq_send(z->sock, "1.0", 3, ZMQ_SNDMORE);
	zmq_send(z->sock, rep.id, rep.id_size, ZMQ_SNDMORE);
	zmq_send(z->sock, rep.status_code, strlen(rep.status_code), ZMQ_SNDMORE);
	zmq_send(z->sock, rep.status_text, strlen(rep.status_text), ZMQ_SNDMORE);
	zmq_send(z->sock, rep.user_id, strlen(rep.user_id), ZMQ_SNDMORE);
	zmq_send(z->sock, "", 0, 0);
out:
	for (size_t i = 0; i < n; i++)
		zmq_msg_close(&msg[i]);
}

static void *run(void *arg)
{
	struct gw_zap *z = arg;

	(void)pthread_setname_np(pthread_self(), "gw-zap"); /* as the acquisition thread's */
	for (;;) {
		zmq_pollitem_t items[2] = { { z->sock, 0, ZMQ_POLLIN, 0 },
					    { NULL, z->stop_fd, ZMQ_POLLIN, 0 } };

		if (zmq_poll(items, 2, -1) < 0) {
			if (errno == EINTR)
				continue;
			gw_log(LOG_ERR, "ZAP handler: zmq_poll: %s; CURVE handshakes now wait",
			       zmq_strerror(errno));
			break;
		}
		if (items[1].revents)
			break;
		if (items[0].revents)
			serve(z);
	}
	return NULL;
}

int gw_zap_start(void *zmq_ctx, struct gw_zap **out, char err[GW_ERR_MAX])
{
	struct gw_zap *z = calloc(1, sizeof *z);
	int zero = 0, r;

	if (!z)
		return -ENOMEM;
	z->stop_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	z->sock = zmq_socket(zmq_ctx, ZMQ_REP);
	if (z->stop_fd < 0 || !z->sock) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "cannot create the ZAP handler's socket: %s",
			 zmq_strerror(errno));
		goto fail;
	}
	zmq_setsockopt(z->sock, ZMQ_LINGER, &zero, sizeof zero);
	if (zmq_bind(z->sock, ZAP_ENDPOINT) < 0) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "cannot bind the ZAP handler on %s: %s", ZAP_ENDPOINT,
			 zmq_strerror(errno));
		goto fail;
	}
	z->log_refused = (struct gw_zapauth_limit){ .interval_s = LOG_INTERVAL_S, .burst = LOG_BURST };
	z->log_allowed = z->log_refused;
	pthread_mutex_init(&z->lock, NULL);
	r = -pthread_create(&z->thread, NULL, run, z);
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "cannot start the ZAP handler thread: %s", strerror(-r));
		pthread_mutex_destroy(&z->lock);
		goto fail;
	}
	*out = z;
	return 0;
fail:
	if (z->sock)
		zmq_close(z->sock);
	if (z->stop_fd >= 0)
		close(z->stop_fd);
	free(z);
	return r ? r : -EINVAL;
}

void gw_zap_stop(struct gw_zap *z)
{
	uint64_t one = 1;

	if (!z)
		return;
	if (write(z->stop_fd, &one, sizeof one) != sizeof one)
		gw_log(LOG_ERR, "cannot stop the ZAP handler: %s", strerror(errno));
	pthread_join(z->thread, NULL);
	zmq_close(z->sock);
	close(z->stop_fd);
	pthread_mutex_destroy(&z->lock);
	gw_zapauth_list_free(z->list);
	free(z);
}

void gw_zap_set_list(struct gw_zap *z, struct gw_zapauth_list *list)
{
	struct gw_zapauth_list *old;

	pthread_mutex_lock(&z->lock);
	old = z->list;
	z->list = list;
	pthread_mutex_unlock(&z->lock);
	gw_zapauth_list_free(old);
}

uint64_t gw_zap_allowed(struct gw_zap *z)
{
	uint64_t n;

	pthread_mutex_lock(&z->lock);
	n = z->allowed;
	pthread_mutex_unlock(&z->lock);
	return n;
}

uint64_t gw_zap_refused(struct gw_zap *z)
{
	uint64_t n;

	pthread_mutex_lock(&z->lock);
	n = z->refused;
	pthread_mutex_unlock(&z->lock);
	return n;
}

size_t gw_zap_list_size(struct gw_zap *z)
{
	size_t n;

	pthread_mutex_lock(&z->lock);
	n = gw_zapauth_list_size(z->list);
	pthread_mutex_unlock(&z->lock);
	return n;
}
