/* gearwatch ctl: commands to a running gearwatchd over its control socket (like chronyc). */
#include <errno.h>
#include <getopt.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "net/protocol.h"

static const char usage_text[] =
	"usage: gearwatch ctl [--config FILE] [--socket PATH] ack|status|learn-baseline [SECONDS]\n\n"
	"Talk to the running gearwatchd through its control socket (control.sock in the state\n"
	"directory; root, the daemon's user or its group only) and print its JSON reply.\n"
	"  ack                      acknowledge the current alarm; it stays acknowledged until\n"
	"                           the condition clears (or worsens)\n"
	"  status                   alarm state, last diagnosis, baseline, captures\n"
	"  learn-baseline [SECONDS] learn a healthy baseline from the next SECONDS of stream\n"
	"                           (default [diagnosis] learn_s); written as\n"
	"                           baseline-learned.json in the state directory and used at once\n\n"
	"  -c, --config FILE   configuration (for [state] directory)\n"
	"  -S, --socket PATH   the socket itself\n"
	"  -h, --help          this text\n"
	"Exit status 0 when the daemon answered ok, 1 when it refused, 3 when it is not running.\n";

#define TIMEOUT_MS 5000
#define BUSY "\"error\":\"busy:"
#define BUSY_ATTEMPTS 10
#define BUSY_RETRY_MS 250

/* One exchange: line to the socket at path, the reply (NUL-terminated) into buf. GW_EXIT_OK
 * or GW_EXIT_UNAVAILABLE (with a message). */
static int ask(const char *path, const char *line, char *buf, size_t size)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	size_t got = 0;
	ssize_t sent;
	int fd;

	snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof sa) < 0) {
		fprintf(stderr, "gearwatch ctl: %s: %s (is gearwatchd running with this [state] "
			"directory?)\n", path, strerror(errno));
		if (fd >= 0)
			close(fd);
		return GW_EXIT_UNAVAILABLE;
	}
	/* a busy daemon answers at accept and closes before reading: the request then meets a
	 * closed socket (EPIPE, not a SIGPIPE that kills us) but its answer is still there */
	sent = send(fd, line, strlen(line), MSG_NOSIGNAL);
	if (sent < 0 ? errno != EPIPE && errno != ECONNRESET : (size_t)sent != strlen(line)) {
		fprintf(stderr, "gearwatch ctl: %s: %s\n", path,
			sent < 0 ? strerror(errno) : "short write");
		close(fd);
		return GW_EXIT_UNAVAILABLE;
	}
	for (;;) {
		struct pollfd p = { fd, POLLIN, 0 };
		ssize_t n;

		if (poll(&p, 1, TIMEOUT_MS) <= 0) {
			fprintf(stderr, "gearwatch ctl: no answer from gearwatchd within %d ms\n",
				TIMEOUT_MS);
			close(fd);
			return GW_EXIT_UNAVAILABLE;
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
		fprintf(stderr, "gearwatch ctl: %s: gearwatchd closed the connection without an "
			"answer\n", path);
		return GW_EXIT_UNAVAILABLE;
	}
	return GW_EXIT_OK;
}

int gw_cmd_ctl(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' }, { "socket", required_argument, NULL, 'S' },
		{ "help", no_argument, NULL, 'h' }, { NULL, 0, NULL, 0 },
	};
	const char *config = NULL, *sock = NULL;
	char path[sizeof(((struct sockaddr_un *)0)->sun_path)], line[300], buf[65536];
	struct gw_config cfg;
	enum gw_ctl_cmd cmd;
	int c, status;

	optind = 1;
	while ((c = gw_cli_getopt(argc, argv, "+c:S:h", opts)) != -1) {
		switch (c) {
		case 'c': config = optarg; break;
		case 'S': sock = optarg; break;
		case 'h': fputs(usage_text, stdout); return GW_EXIT_OK;
		default: return GW_EXIT_USAGE;
		}
	}
	if (optind >= argc || argc - optind > 2 || gw_ctl_cmd_parse(argv[optind], &cmd) < 0 ||
	    (argc - optind == 2 && !gw_ctl_cmd_takes_arg(cmd)))
		return gw_cli_usage_error("expected %s", gw_ctl_usage());
	if (sock) {
		if (strlen(sock) >= sizeof path)
			return gw_cli_usage_error("--socket: path longer than %zu bytes",
						  sizeof path - 1);
		snprintf(path, sizeof path, "%s", sock);
	} else {
		status = gw_cli_load_config(config, &cfg);
		if (status)
			return status;
		if (gw_control_path_for(cfg.state_directory, path, sizeof path) < 0) {
			fprintf(stderr, "gearwatch ctl: [state] directory %s: socket path too long\n",
				cfg.state_directory);
			return GW_EXIT_FAILURE;
		}
	}
	snprintf(line, sizeof line, "%s%s%s\n", argv[optind], argc - optind == 2 ? " " : "",
		 argc - optind == 2 ? argv[optind + 1] : "");
	/* a busy daemon (GW_CONTROL_MAX_CLIENTS being read) frees a slot within
	 * GW_CONTROL_CLIENT_TIMEOUT_MS: asked again, it answers */
	for (int attempt = 1;; attempt++) {
		status = ask(path, line, buf, sizeof buf);
		if (status != GW_EXIT_OK || !strstr(buf, BUSY) || attempt == BUSY_ATTEMPTS)
			break;
		usleep(BUSY_RETRY_MS * 1000);
	}
	if (status != GW_EXIT_OK)
		return status;
	fputs(buf, stdout);
	return strstr(buf, "\"ok\":true") ? GW_EXIT_OK : GW_EXIT_FAILURE;
}
