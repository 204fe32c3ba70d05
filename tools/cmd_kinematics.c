/* gearwatch kinematics: the frequency and order table of the configured stage. */
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"

static const char usage_text[] =
	"usage: gearwatch kinematics [--config FILE] --rpm R [--json]\n\n"
	"Print the shaft, mesh and local-fault frequencies of the configured planetary stage at\n"
	"input speed R (rpm), and each as an order of the input shaft and of the carrier.\n\n"
	"  -c, --config FILE  configuration (default: the installed gearwatch.conf, else\n"
	"                     etc/gearwatch.conf of the source tree)\n"
	"  -r, --rpm R        input shaft speed in rpm (required)\n"
	"  -j, --json         one JSON object instead of the table\n"
	"  -h, --help         this text\n";

static json_t *orders_json(const struct gw_orders *o)
{
	return json_pack("{s:f,s:f,s:f,s:f,s:f}", "mesh", o->mesh, "sun_fault", o->sun_fault,
			 "planet_fault", o->planet_fault, "ring_fault", o->ring_fault,
			 "planet_pass", o->planet_pass);
}

/* NaN (a held carrier has no orders) becomes null, which json_pack cannot express. */
static json_t *number_or_null(double v)
{
	return isfinite(v) ? json_real(v) : json_null();
}

static int print_json(const struct gw_config *cfg, const struct gw_kinematics *k,
		      const struct gw_contact *c, double rpm)
{
	json_t *root = json_object();
	json_t *oc = isfinite(k->orders_carrier.mesh) ? orders_json(&k->orders_carrier) : json_null();

	json_object_set_new(root, "rpm", json_real(rpm));
	json_object_set_new(root, "input_hz", json_real(k->input_hz));
	json_object_set_new(root, "sun_hz", json_real(k->sun_hz));
	json_object_set_new(root, "ring_hz", json_real(k->ring_hz));
	json_object_set_new(root, "carrier_hz", json_real(k->carrier_hz));
	json_object_set_new(root, "planet_hz", json_real(k->planet_hz));
	json_object_set_new(root, "mesh_hz", json_real(k->mesh_hz));
	json_object_set_new(root, "sun_fault_hz", json_real(k->sun_fault_hz));
	json_object_set_new(root, "planet_fault_hz", json_real(k->planet_fault_hz));
	json_object_set_new(root, "planet_fault_both_flanks_hz",
			    json_real(k->planet_fault_both_flanks_hz));
	json_object_set_new(root, "ring_fault_hz", json_real(k->ring_fault_hz));
	json_object_set_new(root, "planet_pass_hz", json_real(k->planet_pass_hz));
	json_object_set_new(root, "ratio", number_or_null(k->ratio));
	json_object_set_new(root, "orders_carrier", oc);
	json_object_set_new(root, "orders_input", orders_json(&k->orders_input));
	json_object_set_new(root, "contact_ratio_sun_planet", json_real(c->sun_planet));
	json_object_set_new(root, "contact_ratio_ring_planet", json_real(c->ring_planet));

	json_t *phases = json_array();

	for (int n = 0; n < cfg->gearbox.n_planets; n++) {
		double gs, gr;

		gw_kin_mesh_phase(&cfg->gearbox, n, &gs, &gr);
		json_array_append_new(phases, json_pack("{s:i,s:f,s:f}", "planet", n + 1, "sun_mesh",
							gs, "ring_mesh", gr));
	}
	json_object_set_new(root, "mesh_phase", phases);

	int r = json_dumpf(root, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(10));

	putchar('\n');
	json_decref(root);
	return r == 0 ? GW_EXIT_OK : GW_EXIT_FAILURE;
}

static void print_row(const char *name, double hz, double oi, double oc)
{
	if (isfinite(oc))
		printf("  %-26s %12.4f Hz %10.4f %10.4f\n", name, hz, oi, oc);
	else
		printf("  %-26s %12.4f Hz %10.4f %10s\n", name, hz, oi, "-");
}

static void print_table(const struct gw_config *cfg, const struct gw_kinematics *k,
			const struct gw_contact *c, double rpm)
{
	const struct gw_gearbox *g = &cfg->gearbox;
	const struct gw_orders *oi = &k->orders_input, *oc = &k->orders_carrier;

	printf("gearbox: Zs=%d Zp=%d Zr=%d, %d planets, %s held, %s input (%s)\n", g->zs, g->zp,
	       g->zr, g->n_planets, gw_member_name(g->held), gw_member_name(g->input), cfg->path);
	printf("input speed %.3f rpm, ratio output/input %.5f\n\n", rpm, k->ratio);
	printf("  %-26s %15s %10s %10s\n", "", "frequency", "order/in", "order/carr");
	print_row("input shaft", k->input_hz, 1.0, k->input_hz / fabs(k->carrier_hz));
	print_row("sun", k->sun_hz, oi->sun, oc->sun);
	print_row("carrier", k->carrier_hz, oi->carrier, oc->carrier);
	print_row("ring", k->ring_hz, oi->ring, oc->ring);
	print_row("planet (absolute)", k->planet_hz, oi->planet, oc->planet);
	print_row("planet rel. carrier", k->planet_rel_carrier_hz,
		  k->planet_rel_carrier_hz / k->input_hz, k->planet_rel_carrier_hz / fabs(k->carrier_hz));
	print_row("sun rel. carrier", k->sun_rel_carrier_hz, k->sun_rel_carrier_hz / k->input_hz,
		  k->sun_rel_carrier_hz / fabs(k->carrier_hz));
	print_row("gear mesh", k->mesh_hz, oi->mesh, oc->mesh);
	print_row("sun local fault", k->sun_fault_hz, oi->sun_fault, oc->sun_fault);
	print_row("planet local fault", k->planet_fault_hz, oi->planet_fault, oc->planet_fault);
	print_row("planet fault (2 flanks)", k->planet_fault_both_flanks_hz,
		  2 * oi->planet_fault, 2 * oc->planet_fault);
	print_row("ring local fault", k->ring_fault_hz, oi->ring_fault, oc->ring_fault);
	print_row("planet pass", k->planet_pass_hz, oi->planet_pass, oc->planet_pass);
	printf("\ncontact ratio: sun-planet %.3f, ring-planet %.3f\n", c->sun_planet, c->ring_planet);
	printf("mesh phase (fraction of a mesh period):");
	for (int n = 0; n < g->n_planets; n++) {
		double gs, gr;

		gw_kin_mesh_phase(g, n, &gs, &gr);
		printf(" P%d sun %.3f ring %.3f%s", n + 1, gs, gr, n + 1 < g->n_planets ? ";" : "\n");
	}
}

int gw_cmd_kinematics(int argc, char **argv)
{
	static const struct option options[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "rpm", required_argument, NULL, 'r' },
		{ "json", no_argument, NULL, 'j' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	const char *config = NULL;
	double rpm = NAN;
	bool json = false;
	int opt;

	optind = 1;
	while ((opt = gw_cli_getopt(argc, argv, "c:r:jh", options)) != -1) {
		switch (opt) {
		case 'c':
			config = optarg;
			break;
		case 'r':
			if (gw_cli_parse_double(optarg, &rpm) < 0 || rpm <= 0 || rpm > 1e6)
				return gw_cli_usage_error("--rpm expects a speed in rpm "
							  "(0 < R <= 1e6), got '%s'", optarg);
			break;
		case 'j':
			json = true;
			break;
		case 'h':
			fputs(usage_text, stdout);
			return GW_EXIT_OK;
		default:
			return GW_EXIT_USAGE;
		}
	}
	if (optind < argc)
		return gw_cli_usage_error("unexpected argument '%s'", argv[optind]);
	if (isnan(rpm))
		return gw_cli_usage_error("--rpm is required");

	struct gw_config cfg;
	struct gw_kinematics k;
	struct gw_contact contact;
	int r = gw_cli_load_config(config, &cfg);

	if (r)
		return r;
	if (gw_kin_compute(&cfg.gearbox, rpm / 60.0, &k) < 0 ||
	    gw_kin_contact_ratios(&cfg.gearbox, &contact) < 0) {
		fprintf(stderr, "gearwatch kinematics: %s: gearbox geometry is invalid\n", cfg.path);
		return GW_EXIT_FAILURE;
	}
	if (json)
		return print_json(&cfg, &k, &contact, rpm);
	print_table(&cfg, &k, &contact, rpm);
	return GW_EXIT_OK;
}
