/* gearwatch: the command-line tool. One binary, subcommands like git or ip. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"

static const struct gw_command commands[] = {
	{ "kinematics", "frequencies and orders of the configured gearbox at a speed", gw_cmd_kinematics },
	{ "analyze", "order tracking, spectra, sidebands and gear metrics of a recording", gw_cmd_analyze },
	{ "subscribe", "print what gearwatchd publishes, report lost messages", gw_cmd_subscribe },
	{ "signatures", "reference fault signatures from the model, for the diagnosis", gw_cmd_signatures },
	{ "simulate", "simulate the rig (healthy, spall, crack, combined) into a WAV recording", gw_cmd_simulate },
	{ "modes", "natural frequencies of the rig model", gw_cmd_modes },
	{ "baseline", "learn the healthy baseline from healthy recordings", gw_cmd_baseline },
	{ "diagnose", "diagnosis and alarm state of recordings, offline", gw_cmd_diagnose },
	{ "ctl", "commands to a running gearwatchd: ack, status, learn-baseline", gw_cmd_ctl },
	{ "plot", "draw a spectrum, order map, TVMS, signal, TSA or trend picture (PNG)", gw_cmd_plot },
	{ "top", "live terminal dashboard of a running gearwatchd", gw_cmd_top },
	{ "keygen", "a CURVE key pair for encrypted publishing (daemon or client)", gw_cmd_keygen },
	{ "compare", "order spectra of a measured and a simulated recording, correlated", gw_cmd_compare },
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
		if (strcmp(argv[1], commands[i].name) == 0)
			return commands[i].run(argc - 1, argv + 1);

	fprintf(stderr, "gearwatch: unknown command '%s'; valid commands:", argv[1]);
	for (size_t i = 0; i < N_COMMANDS; i++)
		fprintf(stderr, " %s", commands[i].name);
	fprintf(stderr, " (see gearwatch --help)\n");
	return GW_EXIT_USAGE;
}
