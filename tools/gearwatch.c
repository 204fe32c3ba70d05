/* gearwatch: the command-line tool. One binary, subcommands like git or ip. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"

/* one line each: tests/integration/docs_in_step.sh reads the names from this table */
static const struct gw_command commands[] = {
	{ "kinematics", "--rpm R [options]", "frequencies and orders of the configured gearbox at a speed", gw_cmd_kinematics },
	{ "analyze", "FILE [options]", "order tracking, spectra, sidebands and gear metrics of a recording", gw_cmd_analyze },
	{ "subscribe", "[ENDPOINT] [options]", "print what gearwatchd publishes, report lost messages", gw_cmd_subscribe },
	{ "signatures", "-o OUT.json [options]", "reference fault signatures from the model, for the diagnosis", gw_cmd_signatures },
	{ "simulate", "--profile SPEC -o OUT.wav|--tvms OUT.csv [options]", "simulate the rig (healthy, spall, crack, combined) into a WAV recording", gw_cmd_simulate },
	{ "modes", "[options]", "natural frequencies of the rig model", gw_cmd_modes },
	{ "baseline", "learn FILE... -o OUT.json [options] | show FILE", "learn the speed-aware healthy baseline from healthy recordings, or show its bins", gw_cmd_baseline },
	{ "diagnose", "FILE... [options]", "diagnosis and alarm state of recordings, offline", gw_cmd_diagnose },
	{ "ctl", "[options] ack|status|learn-baseline [SECONDS]", "commands to a running gearwatchd: ack, status, learn-baseline", gw_cmd_ctl },
	{ "plot", "KIND INPUT -o OUT.png [options]", "draw a spectrum, order map, TVMS, signal, TSA or trend picture (PNG)", gw_cmd_plot },
	{ "top", "[ENDPOINT] [options]", "live terminal dashboard of a running gearwatchd", gw_cmd_top },
	{ "keygen", "[options] BASE", "a CURVE key pair for encrypted publishing (daemon or client)", gw_cmd_keygen },
	{ "compare", "MEASURED SIMULATED [options]", "order spectra of a measured and a simulated recording, correlated", gw_cmd_compare },
	{ "web", "[options]", "the dashboard: a web page and JSON API of the history, live from gearwatchd", gw_cmd_web },
	{ "history", "trend NAME|alarms|spectrum|series [options]", "trends, alarms and spectra stored by gearwatchd in its history", gw_cmd_history },
	{ "bridge", "[options]", "carry the daemon's messages into MQTT and PostgreSQL, store-and-forward", gw_cmd_bridge },
};
#define N_COMMANDS (sizeof commands / sizeof commands[0])

static void usage(FILE *out)
{
	fprintf(out, "usage: gearwatch COMMAND [OPTIONS]\n"
		     "       gearwatch COMMAND --help\n"
		     "       gearwatch --version\n\n"
		     "Planetary gearbox condition monitoring: model, analysis and daemon client.\n\n"
		     "commands:\n");
	for (size_t i = 0; i < N_COMMANDS; i++)
		fprintf(out, "  %-12s %s\n", commands[i].name, commands[i].summary);
	fprintf(out, "\nThe configuration defaults to %s.\n", gw_cli_default_config());
}

/* An unknown first word: the command or option nearest to it when one is close, else the
 * list of commands. */
static int unknown(const char *word)
{
	static const char *const options[] = { "help", "version" };
	const char *names[N_COMMANDS], *near;

	if (word[0] == '-') {
		near = strncmp(word, "--", 2) == 0 ?
			gw_cmdline_nearest(word + 2, options, sizeof options / sizeof options[0]) : NULL;
		if (near)
			return gw_cli_usage_error("unknown option %s; did you mean --%s?", word,
						  near);
		return gw_cli_usage_error("unknown option %s", word);
	}
	for (size_t i = 0; i < N_COMMANDS; i++)
		names[i] = commands[i].name;
	near = gw_cmdline_nearest(word, names, N_COMMANDS);
	if (near)
		return gw_cli_usage_error("unknown command '%s'; did you mean '%s'?", word, near);
	fprintf(stderr, "gearwatch: unknown command '%s'; valid commands:", word);
	for (size_t i = 0; i < N_COMMANDS; i++)
		fprintf(stderr, " %s", commands[i].name);
	fprintf(stderr, " (see gearwatch --help)\n");
	return GW_EXIT_USAGE;
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		usage(stderr);
		return GW_EXIT_USAGE;
	}
	if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
	    strcmp(argv[1], "help") == 0) {
		usage(stdout);
		return GW_EXIT_OK;
	}
	if (strcmp(argv[1], "--version") == 0) {
		printf("gearwatch %s\n", GW_VERSION);
		return GW_EXIT_OK;
	}
	for (size_t i = 0; i < N_COMMANDS; i++)
		if (strcmp(argv[1], commands[i].name) == 0) {
			gw_cli_set_command(&commands[i]);
			return commands[i].run(argc - 1, argv + 1);
		}
	return unknown(argv[1]);
}
