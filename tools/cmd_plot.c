/* gearwatch plot: the pictures a gear engineer looks at, drawn by gnuplot from numbers the
 * project's own C computes (filerun.h runs common/dsp/analysis.h over a recording; plot_gp.h
 * writes the data files and the script). This file is the command: its options, then the
 * kind's function, one file per kind in tools/plot/ (plot.h). */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "plot/plot.h"
#include "plot_gp.h"

static const char usage_text[] =
	"usage: gearwatch plot KIND INPUT -o OUT.png [OPTIONS]\n\n"
	"Draw one picture with gnuplot (pngcairo). INPUT is a recording (WAV with its sidecar\n"
	"JSON, as `gearwatch simulate` writes) for spectrum, ordermap, signal, tsa and rms; the\n"
	"CSV of `gearwatch simulate --tvms` for tvms; the daemon's event log (events.jsonl) or\n"
	"the output of `gearwatch subscribe --json` for trend. The numbers are computed by the\n"
	"project's analysis (the daemon's code); --data DIR keeps them with the gnuplot script.\n\n"
	"kinds:\n"
	"  spectrum   averaged order spectrum (--frequency: frequency spectrum) of one sensor,\n"
	"             mesh harmonics and the sun, planet, ring and planet-pass sideband families\n"
	"             marked at the lines that survive the planet phasing (docs/theory.md section 3)\n"
	"  ordermap   order vs input rpm of a run-up (colour: dB re the map's strongest bin)\n"
	"  tvms       each mesh's stiffness over time, defect drops marked\n"
	"  signal     time signal of one sensor, fault periods marked from the tacho speed\n"
	"  tsa        carrier synchronous average, and McFadden's planet-separated averages\n"
	"             (one per planet over its own revolution, one for the sun)\n"
	"  trend      features and alarm state over time\n"
	"  rms        acceleration RMS of one sensor over each planet-pass period (1/N carrier\n"
	"             revolution, from the tacho) against the input speed: a run-up's level\n"
	"             against speed, with a speed-squared line and the fitted slope\n\n"
	"options:\n"
	"  -o, --output OUT.png   the picture (required)\n"
	"  -c, --config FILE      configuration (default: the installed gearwatch.conf, else\n"
	"                         etc/gearwatch.conf of the source tree); a recording's sidecar\n"
	"                         replaces its sensors and tacho\n"
	"  -s, --size WxH         pixels (default 1000x600)\n"
	"  -d, --data DIR         write and keep the data files and plot.gp in DIR\n"
	"  -S, --sensor NAME      accelerometer (default: the first)\n"
	"      --orders LO:HI     spectrum, ordermap: order range shown (reference orders;\n"
	"                         default 0 to the analysed maximum)\n"
	"      --frequency        spectrum: frequency spectrum in Hz instead of orders\n"
	"      --linear           spectrum: linear amplitude axis (default logarithmic)\n"
	"      --from S           signal, tvms: start time in seconds (default 0)\n"
	"      --duration S       signal, tvms: seconds shown (default 0.5)\n"
	"      --fault LIST       signal: sun,planet,ring, all or none (default from the sidecar's\n"
	"                         condition: crack -> sun, spall -> planet, else sun,planet)\n"
	"      --map-revs R       ordermap: carrier revolutions per row (default 1: resolution\n"
	"                         1 order, a row every 0.34 s at 890 rpm)\n"
	"      --revs N           tsa: carrier revolutions averaged (default all)\n"
	"  -f, --feature NAME     trend: a feature or alarm to draw (repeatable, up to 8;\n"
	"                         default the alarm rules' features, then the sb_*_db ones)\n"
	"      --stream-time      trend: the daemon's stream time on the x axis (default: the\n"
	"                         wall clock; a fast replay spans only a second of it)\n"
	"  -t, --title TEXT       title (default: kind and input)\n"
	"  -h, --help             this text\n\n"
	"Exit status 0, 1 on unreadable input or a gnuplot failure, 2 on usage errors.\n";

static int parse_faults(const char *s, unsigned *out)
{
	char buf[64], *save = NULL;
	unsigned f = 0;

	/* none: no marks (a run-up's periods change, and marks at the mean speed would mislead) */
	if (strcmp(s, "none") == 0) {
		*out = 0;
		return 0;
	}
	snprintf(buf, sizeof buf, "%s", s);
	for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
		if (strcmp(t, "sun") == 0)
			f |= GW_PLOT_FAULT_SUN;
		else if (strcmp(t, "planet") == 0)
			f |= GW_PLOT_FAULT_PLANET;
		else if (strcmp(t, "ring") == 0)
			f |= GW_PLOT_FAULT_RING;
		else if (strcmp(t, "all") == 0)
			f |= GW_PLOT_FAULT_SUN | GW_PLOT_FAULT_PLANET | GW_PLOT_FAULT_RING;
		else
			return -EINVAL;
	}
	*out = f;
	return f ? 0 : -EINVAL;
}

/* recording: the input is a recording (with --config and --sensor), else a text file */
static const struct plot_kind {
	const char *name;
	int (*draw)(struct gw_plot *p);
	bool recording;
} kinds[] = {
	{ "spectrum", gw_plot_spectrum, true }, { "ordermap", gw_plot_ordermap, true },
	{ "tvms", gw_plot_tvms, false },         { "signal", gw_plot_signal, true },
	{ "tsa", gw_plot_tsa, true },            { "trend", gw_plot_trend, false },
	{ "rms", gw_plot_rms, true },
};

static int draw(const struct plot_kind *k, const struct gw_plot_args *a)
{
	struct gw_plot p;
	int st = k->recording ? gw_plot_open_recording(&p, a) : gw_plot_open_text(&p, a);

	if (!st)
		st = k->draw(&p);
	gw_plot_close(&p);
	return st;
}

enum { O_ORDERS = 256, O_FREQ, O_LINEAR, O_FROM, O_DURATION, O_FAULT, O_REVS, O_STREAM, O_MAP_REVS };

/* The value of one option into a: an exit status, or -1 to go on. */
static int take_option(int opt, struct gw_plot_args *a)
{
	switch (opt) {
	case 'o':
		a->output = optarg;
		break;
	case 'c':
		a->config = optarg;
		break;
	case 's':
		if (gw_gp_parse_size(optarg, &a->width, &a->height) < 0)
			return gw_cli_usage_error("--size expects WxH in pixels (16..10000 each), "
						  "got '%s'", optarg);
		break;
	case 'd':
		a->data_dir = optarg;
		break;
	case 'S':
		a->sensor = optarg;
		break;
	case O_ORDERS:
		if (gw_cli_parse_range(optarg, &a->order_lo, &a->order_hi) < 0)
			return gw_cli_usage_error("--orders expects LO:HI with 0 <= LO < HI, "
						  "got '%s'", optarg);
		break;
	case O_FREQ:
		a->frequency = true;
		break;
	case O_LINEAR:
		a->linear = true;
		break;
	case O_FROM:
		if (gw_cli_parse_double(optarg, &a->from_s) < 0 || a->from_s < 0)
			return gw_cli_usage_error("--from expects seconds >= 0, got '%s'", optarg);
		break;
	case O_DURATION:
		if (gw_cli_parse_double(optarg, &a->duration_s) < 0 || a->duration_s <= 0 ||
		    a->duration_s > 60)
			return gw_cli_usage_error("--duration expects seconds (0 < S <= 60), "
						  "got '%s'", optarg);
		break;
	case O_FAULT:
		if (parse_faults(optarg, &a->faults) < 0)
			return gw_cli_usage_error("--fault expects sun, planet, ring or all, "
						  "comma-separated, or none; got '%s'", optarg);
		a->faults_given = true;
		break;
	case O_REVS:
		if (gw_cli_parse_double(optarg, &a->revs) < 0 || a->revs < 2)
			return gw_cli_usage_error("--revs expects a number of carrier revolutions "
						  ">= 2, got '%s'", optarg);
		break;
	case O_MAP_REVS:
		if (gw_cli_parse_double(optarg, &a->map_revs) < 0 || a->map_revs < 0.25 ||
		    a->map_revs > 1000)
			return gw_cli_usage_error("--map-revs expects carrier revolutions per row "
						  "(0.25..1000), got '%s'", optarg);
		break;
	case O_STREAM:
		a->stream_time = true;
		break;
	case 'f':
		if (a->n_features == GW_PLOT_MAX_TREND)
			return gw_cli_usage_error("at most 8 --feature options (got '%s' too)",
						  optarg);
		a->feature[a->n_features++] = optarg;
		break;
	case 't':
		a->title = optarg;
		break;
	}
	return -1;
}

struct plot_args {
	struct gw_plot_args a;
	size_t kind;              /* index into kinds[] */
};

/* An exit status, or -1 to go on. */
static int parse_args(int argc, char **argv, struct plot_args *args)
{
	static const struct option options[] = {
		{ "output", required_argument, NULL, 'o' },
		{ "config", required_argument, NULL, 'c' },
		{ "size", required_argument, NULL, 's' },
		{ "data", required_argument, NULL, 'd' },
		{ "sensor", required_argument, NULL, 'S' },
		{ "orders", required_argument, NULL, O_ORDERS },
		{ "frequency", no_argument, NULL, O_FREQ },
		{ "linear", no_argument, NULL, O_LINEAR },
		{ "from", required_argument, NULL, O_FROM },
		{ "duration", required_argument, NULL, O_DURATION },
		{ "fault", required_argument, NULL, O_FAULT },
		{ "revs", required_argument, NULL, O_REVS },
		{ "stream-time", no_argument, NULL, O_STREAM },
		{ "map-revs", required_argument, NULL, O_MAP_REVS },
		{ "feature", required_argument, NULL, 'f' },
		{ "title", required_argument, NULL, 't' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	struct gw_plot_args *a = &args->a;
	int opt, st;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "o:c:s:d:S:f:t:h", options)) != -1) {
		switch (opt) {
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		case '?':
			return GW_EXIT_USAGE;
		default:
			st = take_option(opt, a);
			if (st >= 0)
				return st;
		}
	}
	if (argc - optind != 2)
		return gw_cli_usage_error("expected KIND and INPUT");
	a->kind = argv[optind];
	a->input = argv[optind + 1];
	if (!a->output)
		return gw_cli_usage_error("-o OUT.png is required (plotting %s)", a->kind);
	for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
		if (strcmp(a->kind, kinds[i].name) == 0) {
			args->kind = i;
			return -1;
		}
	return gw_cli_usage_error("unknown kind '%s'; valid: spectrum ordermap tvms signal tsa "
				  "trend rms", a->kind);
}

int gw_cmd_plot(int argc, char **argv)
{
	struct plot_args args = {
		.a = { .width = 1000, .height = 600, .duration_s = 0.5, .map_revs = 1 },
	};
	const int st = parse_args(argc, argv, &args);

	return st >= 0 ? st : draw(&kinds[args.kind], &args.a);
}
