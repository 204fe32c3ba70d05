#define _GNU_SOURCE
#include "control.h"

#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "base/clock.h"

/* A connection being read: nothing the main loop does waits on it. */
struct client {
	int fd;                     /* -1: a free slot */
	size_t n;
	char line[GW_CONTROL_LINE_MAX + 1];
	uint64_t deadline_ns;
};

struct gw_control {
	int fd, ep;                 /* the listening socket; an epoll set of it and the clients */
	char path[sizeof(((struct sockaddr_un *)0)->sun_path)];
	gw_control_fn fn;
	void *user;
	ino_t ino;          /* of our socket file: a reload's new socket is not ours to unlink */
	struct client cl[GW_CONTROL_MAX_CLIENTS];
	struct gw_control_stats st;
};

static void watch(struct gw_control *c, int fd)
{
	struct epoll_event ev = { .events = EPOLLIN, .data.fd = fd };

	epoll_ctl(c->ep, EPOLL_CTL_ADD, fd, &ev);
}

int gw_control_new(const char *state_dir, gw_control_fn fn, void *user,
		   struct gw_control **out, char err[GW_ERR_MAX])
{
	struct gw_control *c = calloc(1, sizeof *c);
	struct sockaddr_un sa = { .sun_family = AF_UNIX };

	if (!c) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		return -ENOMEM;
	}
	c->fn = fn;
	c->user = user;
	c->fd = c->ep = -1;
	for (size_t i = 0; i < GW_CONTROL_MAX_CLIENTS; i++)
		c->cl[i].fd = -1;
	if (gw_control_path_for(state_dir, c->path, sizeof c->path) < 0) {
		snprintf(err, GW_ERR_MAX, "[state] directory %.300s: the control socket path is "
			 "longer than %zu bytes", state_dir, sizeof c->path - 1);
		free(c);
		return -ENAMETOOLONG;
	}
	memcpy(sa.sun_path, c->path, sizeof c->path);
	/* the same directory the event log creates; the socket may come first */
	if (mkdir(state_dir, 0750) < 0 && errno != EEXIST) {
		const int e = errno;

		snprintf(err, GW_ERR_MAX, "[state] directory %.300s: %s", state_dir, strerror(e));
		free(c);
		return -e;
	}
	c->fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	c->ep = epoll_create1(EPOLL_CLOEXEC);
	/* a stale socket of a previous run is replaced; a live daemon keeps its lock elsewhere */
	unlink(c->path);
	if (c->fd < 0 || c->ep < 0 || bind(c->fd, (struct sockaddr *)&sa, sizeof sa) < 0 ||
	    chmod(c->path, 0660) < 0 || listen(c->fd, 8) < 0) {
		const int e = errno;

		snprintf(err, GW_ERR_MAX, "control socket %s: %s", c->path, strerror(e));
		if (c->fd >= 0)
			close(c->fd);
		if (c->ep >= 0)
			close(c->ep);
		free(c);
		return -e;
	}
	watch(c, c->fd);
	struct stat st;

	if (stat(c->path, &st) == 0)
		c->ino = st.st_ino;
	*out = c;
	return 0;
}

static void drop(struct gw_control *c, struct client *k)
{
	epoll_ctl(c->ep, EPOLL_CTL_DEL, k->fd, NULL);
	close(k->fd);
	k->fd = -1;
	k->n = 0;
}

void gw_control_free(struct gw_control *c)
{
	if (!c)
		return;
	for (size_t i = 0; i < GW_CONTROL_MAX_CLIENTS; i++)
		if (c->cl[i].fd >= 0)
			drop(c, &c->cl[i]);
	if (c->fd >= 0) {
		struct stat st;

		close(c->fd);
		if (stat(c->path, &st) == 0 && st.st_ino == c->ino)
			unlink(c->path);
	}
	if (c->ep >= 0)
		close(c->ep);
	free(c);
}

int gw_control_fd(const struct gw_control *c)
{
	return c->ep;
}

/* One line of JSON. The socket is non-blocking: a reply that does not fit the socket's
 * buffer (a client that does not read) is cut, not waited for. */
static void reply(int fd, json_t *o)
{
	char *s = o ? json_dumps(o, JSON_COMPACT) : NULL;

	if (s) {
		const size_t len = strlen(s);

		if (send(fd, s, len, MSG_NOSIGNAL | MSG_DONTWAIT) == (ssize_t)len &&
		    send(fd, "\n", 1, MSG_NOSIGNAL | MSG_DONTWAIT) == 1) {
			/* nothing to do: the client reads until we close */
		}
	}
	free(s);
	json_decref(o);
}

static json_t *refusal(const char *why)
{
	return json_pack("{s:b, s:s}", "ok", 0, "error", why);
}

static bool allowed(int fd, char why[128])
{
	struct ucred cr;
	socklen_t len = sizeof cr;

	if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len) < 0) {
		snprintf(why, 128, "permission denied: peer credentials unknown");
		return false;
	}
	if (cr.uid == 0 || cr.uid == geteuid() || cr.gid == getegid())
		return true;
	snprintf(why, 128, "permission denied: uid %u is neither root, the daemon's uid %u nor "
		 "in its group %u", (unsigned)cr.uid, (unsigned)geteuid(), (unsigned)getegid());
	return false;
}

/* The request of k (complete: its newline, its end, or its limit), answered. */
static void serve(struct gw_control *c, struct client *k, size_t len)
{
	char arg[GW_CONTROL_LINE_MAX + 1], why[GW_CONTROL_LINE_MAX + 64];
	enum gw_ctl_cmd cmd;
	json_t *o;

	if (gw_ctl_parse_line(k->line, len, &cmd, arg, why) < 0) {
		c->st.malformed++;
		reply(k->fd, refusal(why));
		drop(c, k);
		return;
	}
	o = c->fn(cmd, arg[0] ? arg : NULL, c->user);
	if (o && !json_object_get(o, "ok"))
		json_object_set_new(o, "ok", json_true());
	c->st.served++;
	reply(k->fd, o);
	drop(c, k);
}

/* What k has sent; served once its line is complete. */
static void take(struct gw_control *c, struct client *k)
{
	for (;;) {
		const ssize_t got = read(k->fd, k->line + k->n, sizeof k->line - k->n);
		const char *nl;

		if (got < 0 && (errno == EAGAIN || errno == EINTR))
			return;
		if (got <= 0) {
			/* its end: what it sent is its request */
			serve(c, k, k->n);
			return;
		}
		nl = memchr(k->line + k->n, '\n', (size_t)got);
		k->n += (size_t)got;
		if (nl) {
			serve(c, k, (size_t)(nl - k->line));
			return;
		}
		if (k->n == sizeof k->line) {
			c->st.oversize++;
			serve(c, k, k->n); /* refused as longer than the limit */
			return;
		}
	}
}

/* At most GW_CONTROL_ACCEPT_PER_TURN a turn, so that a local connection storm costs the
 * main thread a bounded time before it goes back to processing; the rest wait in the
 * listen backlog for the next turn. */
static void accept_some(struct gw_control *c, uint64_t now)
{
	for (int turn = 0; turn < GW_CONTROL_ACCEPT_PER_TURN; turn++) {
		const int fd = accept4(c->fd, NULL, NULL, SOCK_CLOEXEC | SOCK_NONBLOCK);
		struct client *k = NULL;
		char why[128];

		if (fd < 0)
			return;
		if (!allowed(fd, why)) {
			c->st.refused_permission++;
			reply(fd, refusal(why));
			close(fd);
			continue;
		}
		for (size_t i = 0; i < GW_CONTROL_MAX_CLIENTS && !k; i++)
			if (c->cl[i].fd < 0)
				k = &c->cl[i];
		if (!k) {
			c->st.refused_busy++;
			snprintf(why, sizeof why, "busy: %d requests are being read; try again",
				 GW_CONTROL_MAX_CLIENTS);
			reply(fd, refusal(why));
			close(fd);
			continue;
		}
		k->fd = fd;
		k->n = 0;
		k->deadline_ns = now + (uint64_t)GW_CONTROL_CLIENT_TIMEOUT_MS * 1000000u;
		watch(c, fd);
		/* a client that wrote before we accepted: its line is there already */
		take(c, k);
	}
}

void gw_control_on_readable(struct gw_control *c)
{
	struct epoll_event ev[GW_CONTROL_MAX_CLIENTS + 1];
	const uint64_t now = gw_now_ns();
	const int n = epoll_wait(c->ep, ev, GW_CONTROL_MAX_CLIENTS + 1, 0);

	for (int i = 0; i < n; i++) {
		if (ev[i].data.fd == c->fd) {
			accept_some(c, now);
			continue;
		}
		for (size_t j = 0; j < GW_CONTROL_MAX_CLIENTS; j++)
			if (c->cl[j].fd == ev[i].data.fd) {
				take(c, &c->cl[j]);
				break;
			}
	}
	gw_control_tick(c, now);
}

void gw_control_tick(struct gw_control *c, uint64_t now_ns)
{
	char why[128];

	for (size_t i = 0; i < GW_CONTROL_MAX_CLIENTS; i++) {
		struct client *k = &c->cl[i];

		if (k->fd < 0 || now_ns < k->deadline_ns)
			continue;
		c->st.timed_out++;
		snprintf(why, sizeof why, "no complete request within %d ms",
			 GW_CONTROL_CLIENT_TIMEOUT_MS);
		reply(k->fd, refusal(why));
		drop(c, k);
	}
}

void gw_control_set_user(struct gw_control *c, void *user)
{
	c->user = user;
}

void gw_control_stats(const struct gw_control *c, struct gw_control_stats *s)
{
	*s = c->st;
}
