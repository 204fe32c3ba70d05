/* gearwatchd: the condition-monitoring service (gearwatchd(8)). */
#include <getopt.h>
#include <stdio.h>

#include "base/cmdline.h"
#include "service.h"

#ifndef GW_SYSCONFDIR
#define GW_SYSCONFDIR "/etc"
#endif

static const char usage_line[] =
	"usage: gearwatchd [--config FILE] [--check-config]; see gearwatchd --help\n";

static void usage(FILE *out)
{
	fprintf(out,
		"usage: gearwatchd [--config FILE] [--check-config]\n"
		"       gearwatchd --version\n"
		"\n"
		"Planetary gearbox condition monitoring service: reads accelerometers and a tacho\n"
		"from a recording, ALSA, SocketCAN or a candump log, tracks orders, computes\n"
		"features and threshold alarms and publishes them over ZeroMQ as\n"
		"[topic, JSON] with topics alarm.MACHINE, features.MACHINE, status.MACHINE.\n"
		"\n"
		"  -c, --config FILE   configuration (default %s/gearwatch/gearwatch.conf)\n"
		"  -n, --check-config  load and check the configuration and inputs, then exit\n"
		"  -V, --version       print the version and exit\n"
		"  -h, --help          this text\n"
		"\n"
		"Signals: SIGHUP reloads the configuration (a bad one is refused and the running\n"
		"one stays), SIGTERM and SIGINT stop cleanly with exit status 0.\n"
		"Exit status: 0 stopped or input ended, 1 configuration, input or runtime error,\n"
		"2 usage.\n",
		GW_SYSCONFDIR);
}

static const struct option opts[] = {
	{ "config", required_argument, NULL, 'c' },
	{ "check-config", no_argument, NULL, 'n' },
	{ "version", no_argument, NULL, 'V' },
	{ "help", no_argument, NULL, 'h' },
	{ NULL, 0, NULL, 0 },
};

int main(int argc, char **argv)
{
	const char *config = GW_SYSCONFDIR "/gearwatch/gearwatch.conf";
	int check = 0, c;

	while ((c = gw_cmdline_getopt(argc, argv, "c:nVh", opts, "gearwatchd")) != -1) {
		switch (c) {
		case 'c':
			config = optarg;
			break;
		case 'n':
			check = 1;
			break;
		case 'V':
			printf("gearwatchd %s\n", GW_VERSION);
			return 0;
		case 'h':
			usage(stdout);
			return 0;
		default:
			fputs(usage_line, stderr);
			return 2;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "gearwatchd: unexpected argument '%s'\n%s", argv[optind], usage_line);
		return 2;
	}
	return check ? gw_service_check_config(config) : gw_service_run(config);
}
