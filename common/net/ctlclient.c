#include "ctlclient.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#define BUSY "\"error\":\"busy:"

/* One exchange; 0 or a negative errno with err. */
static int exchange(const char *path, const char *line, int timeout_ms, char *buf, size_t size,
		    char err[GW_ERR_MAX])
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	size_t got = 0;
	ssize_t sent;
	int fd, e;

	if (strlen(path) >= sizeof sa.sun_path) {
		gw_errf(err, "%s: socket path longer than %zu bytes", path, sizeof sa.sun_path - 1);
		return -ENAMETOOLONG;
	}
	snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa) < 0) {
		e = errno;
		gw_errf(err, "%s: %s (is gearwatchd running with this [state] directory?)", path,
			strerror(e));
		if (fd >= 0)
			close(fd);
		return -e;
	}
	/* a busy daemon answers at accept and closes before reading: the request then meets a
	 * closed socket (EPIPE, not a SIGPIPE that kills us) but its answer is still there */
	sent = send(fd, line, strlen(line), MSG_NOSIGNAL);
	if (sent < 0 ? errno != EPIPE && errno != ECONNRESET : (size_t)sent != strlen(line)) {
		e = sent < 0 ? errno : EIO;
		gw_errf(err, "%s: %s", path, sent < 0 ? strerror(e) : "short write");
		close(fd);
		return -e;
	}
	for (;;) {
		struct pollfd p = { fd, POLLIN, 0 };
		ssize_t n;

		if (poll(&p, 1, timeout_ms) <= 0) {
			gw_errf(err, "no answer from gearwatchd within %d ms", timeout_ms);
			close(fd);
			return -ETIMEDOUT;
		}
		n = read(fd, buf + got, size - 1 - got);
		if (n <= 0)
			break;
		got += (size_t)n;
		if (got == size - 1)
			break;
	}
	close(fd);
	buf[got] = 0;
	if (!got) {
		gw_errf(err, "%s: gearwatchd closed the connection without an answer", path);
		return -ECONNRESET;
	}
	return 0;
}

int gw_ctl_request(const char *path, const char *line, int timeout_ms, int attempts,
		   char *reply, size_t size, char err[GW_ERR_MAX])
{
	int r;

	if (size < 2) {
		gw_errf(err, "no room for a reply");
		return -EINVAL;
	}
	for (int attempt = 1;; attempt++) {
		r = exchange(path, line, timeout_ms, reply, size, err);
		if (r < 0 || !strstr(reply, BUSY) || attempt >= attempts)
			return r;
		usleep(GW_CTL_BUSY_RETRY_MS * 1000);
	}
}
