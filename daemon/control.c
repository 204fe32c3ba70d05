#define _GNU_SOURCE
#include "control.h"

#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>


struct gw_control {
	int fd;
	char path[sizeof(((struct sockaddr_un *)0)->sun_path)];
	gw_control_fn fn;
	void *user;
	ino_t ino;          /* of our socket file: a reload's new socket is not ours to unlink */
};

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
	c->fd = -1;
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
	/* a stale socket of a previous run is replaced; a live daemon keeps its lock elsewhere */
	unlink(c->path);
	if (c->fd < 0 || bind(c->fd, (struct sockaddr *)&sa, sizeof sa) < 0 ||
	    chmod(c->path, 0660) < 0 || listen(c->fd, 8) < 0) {
		const int e = errno;

		snprintf(err, GW_ERR_MAX, "control socket %s: %s", c->path, strerror(e));
		if (c->fd >= 0)
			close(c->fd);
		free(c);
		return -e;
	}
	struct stat st;

	if (stat(c->path, &st) == 0)
		c->ino = st.st_ino;
	*out = c;
	return 0;
}

void gw_control_free(struct gw_control *c)
{
	if (!c)
		return;
	if (c->fd >= 0) {
		struct stat st;

		close(c->fd);
		if (stat(c->path, &st) == 0 && st.st_ino == c->ino)
			unlink(c->path);
	}
	free(c);
}

int gw_control_fd(const struct gw_control *c)
{
	return c->fd;
}

static void reply(int fd, json_t *o)
{
	char *s = o ? json_dumps(o, JSON_COMPACT) : NULL;

	if (s) {
		const size_t len = strlen(s);

		if (write(fd, s, len) == (ssize_t)len && write(fd, "\n", 1) == 1) {
			/* nothing to do: the client reads until we close */
		}
	}
	free(s);
	json_decref(o);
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

/* {"ok": false, "error": "WHAT (expected ack, status or ...)"} */
static json_t *refusal(const char *what)
{
	char why[GW_CONTROL_LINE_MAX + 128];

	snprintf(why, sizeof why, "%s (expected %s)", what, gw_ctl_usage());
	return json_pack("{s:b, s:s}", "ok", 0, "error", why);
}

static void serve(struct gw_control *c, int fd)
{
	struct timeval tv = { 0, GW_CONTROL_CLIENT_TIMEOUT_MS * 1000 };
	char line[GW_CONTROL_LINE_MAX + 1], why[128];
	size_t n = 0;
	char *word, *arg, *save = NULL;
	enum gw_ctl_cmd cmd;
	json_t *o;

	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
	setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
	if (!allowed(fd, why)) {
		reply(fd, json_pack("{s:b, s:s}", "ok", 0, "error", why));
		return;
	}
	while (n < GW_CONTROL_LINE_MAX) {
		const ssize_t got = read(fd, line + n, GW_CONTROL_LINE_MAX - n);

		if (got <= 0)
			break;
		n += (size_t)got;
		if (memchr(line, '\n', n))
			break;
	}
	line[n] = 0;
	line[strcspn(line, "\r\n")] = 0;
	word = strtok_r(line, " \t", &save);
	arg = word ? strtok_r(NULL, " \t", &save) : NULL;
	if (!word) {
		reply(fd, refusal("empty command"));
		return;
	}
	if (gw_ctl_cmd_parse(word, &cmd) < 0) {
		snprintf(why, sizeof why, "unknown command '%.64s'", word);
		reply(fd, refusal(why));
		return;
	}
	if (arg && (!gw_ctl_cmd_takes_arg(cmd) || strtok_r(NULL, " \t", &save))) {
		snprintf(why, sizeof why, "%s: too many arguments", word);
		reply(fd, refusal(why));
		return;
	}
	o = c->fn(cmd, arg, c->user);
	if (o && !json_object_get(o, "ok"))
		json_object_set_new(o, "ok", json_true());
	reply(fd, o);
}

void gw_control_on_readable(struct gw_control *c)
{
	for (;;) {
		const int fd = accept4(c->fd, NULL, NULL, SOCK_CLOEXEC);

		if (fd < 0)
			return;
		/* accepted sockets do not inherit O_NONBLOCK; the timeouts bound the wait */
		serve(c, fd);
		close(fd);
	}
}

void gw_control_set_user(struct gw_control *c, void *user)
{
	c->user = user;
}
