/* gearwatch ctl: commands to a running gearwatchd over its control socket (like chronyc). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/un.h>

#include "cli.h"
#include "commands.h"
#include "net/ctlclient.h"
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
#define BUSY_ATTEMPTS 10

int gw_cmd_ctl(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' }, { "socket", required_argument, NULL, 'S' },
		{ "help", no_argument, NULL, 'h' }, { NULL, 0, NULL, 0 },
	};
	const char *config = NULL, *sock = NULL;
	char path[sizeof(((struct sockaddr_un *)0)->sun_path)], line[300], buf[65536];
	char err[GW_ERR_MAX];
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
	if (gw_ctl_request(path, line, TIMEOUT_MS, BUSY_ATTEMPTS, buf, sizeof buf, err) < 0) {
		fprintf(stderr, "gearwatch ctl: %s\n", err);
		return GW_EXIT_UNAVAILABLE;
	}
	fputs(buf, stdout);
	return strstr(buf, "\"ok\":true") ? GW_EXIT_OK : GW_EXIT_FAILURE;
}
