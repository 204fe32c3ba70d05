#include "kinematics.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static const char *const member_names[] = {
	[GW_MEMBER_SUN] = "sun", [GW_MEMBER_RING] = "ring", [GW_MEMBER_CARRIER] = "carrier",
};

int gw_member_parse(const char *name, enum gw_member *out)
{
	for (size_t i = 0; i < sizeof member_names / sizeof member_names[0]; i++) {
		if (strcmp(name, member_names[i]) == 0) {
			*out = (enum gw_member)i;
			return 0;
		}
	}
	return -EINVAL;
}

const char *gw_member_name(enum gw_member m)
{
	return (unsigned)m < sizeof member_names / sizeof member_names[0] ? member_names[m] : "?";
}

void gw_gearbox_default(struct gw_gearbox *g)
{
	*g = (struct gw_gearbox){
		.zs = 16, .zp = 24, .zr = 65, .n_planets = 3,
		.module_mm = 4.2, .pressure_angle_deg = 25.0, .addendum_coeff = 1.0,
		.face_width_mm = 20.0,
		.held = GW_MEMBER_RING, .input = GW_MEMBER_SUN,
	};
}

/* The first thing wrong with g and the [gearbox] keys that hold it, or NULL. */
static const char *gearbox_fault(const struct gw_gearbox *g, const char *const **keys)
{
	static const char *const teeth[] = { "sun_teeth", "planet_teeth", NULL };
	static const char *const ring[] = { "ring_teeth", NULL };
	static const char *const planets[] = { "planets", NULL };
	static const char *const module[] = { "module_mm", NULL };
	static const char *const angle[] = { "pressure_angle_deg", NULL };
	static const char *const held[] = { "held", NULL };

	if (g->zs < 6 || g->zp < 6)
		return *keys = teeth, "sun and planets need at least 6 teeth";
	if (g->zr <= g->zp + 2)
		return *keys = ring, "the ring needs more teeth than a planet (Zr > Zp + 2)";
	if (abs(g->zr - g->zs - 2 * g->zp) > 2)
		return *keys = ring, "the sun and planets do not fit the ring: Zr - Zs - 2 Zp must "
				     "be within +/-2 (what profile shift can absorb)";
	if (g->n_planets < 1)
		return *keys = planets, "a stage needs at least one planet";
	if (g->module_mm <= 0)
		return *keys = module, "module must be positive";
	if (g->pressure_angle_deg <= 0 || g->pressure_angle_deg >= 45)
		return *keys = angle, "pressure angle must be between 0 and 45 degrees";
	if (g->held == g->input)
		return *keys = held, "the held member cannot also be the input";
	return NULL;
}

int gw_gearbox_check(const struct gw_gearbox *g, const char **why)
{
	const char *const *keys;
	const char *reason = gearbox_fault(g, &keys);

	if (why)
		*why = reason;
	return reason ? -EINVAL : 0;
}

int gw_gearbox_validate(const struct gw_gearbox *g, struct gw_check *c)
{
	static const char *const planets[] = { "planets", NULL };
	static const char *const profile[] = { "module_mm", "addendum_coeff", "shift_sun",
					       "shift_planet", "shift_ring", NULL };
	const char *const *keys;
	const char *reason = gearbox_fault(g, &keys);
	struct gw_contact contact;

	if (reason)
		return gw_check_fail(c, keys, "%s", reason);
	if (!gw_gearbox_equally_spaceable(g))
		return gw_check_fail(c, planets, "%d planets cannot be equally spaced: (sun_teeth + "
				     "ring_teeth) / planets must be an integer and neighbouring "
				     "planets must not touch", g->n_planets);
	if (gw_kin_contact_ratios(g, &contact) < 0)
		return gw_check_fail(c, profile, "contact ratio below 1 with this module, addendum "
				     "and profile shift: the teeth cannot mesh continuously");
	return 0;
}

/* Speeds of sun, ring, carrier for input speed f with one member held.
 * Willis: Zs (w_s - w_c) + Zr (w_r - w_c) = 0. */
static void solve_speeds(const struct gw_gearbox *g, double f, double *ws, double *wr, double *wc)
{
	const double zs = g->zs, zr = g->zr;
	double s = 0, r = 0, c = 0;

	switch (g->held) {
	case GW_MEMBER_RING: /* w_s = w_c (Zs + Zr) / Zs */
		if (g->input == GW_MEMBER_SUN) {
			s = f;
			c = f * zs / (zs + zr);
		} else {
			c = f;
			s = f * (zs + zr) / zs;
		}
		break;
	case GW_MEMBER_SUN: /* w_r = w_c (Zs + Zr) / Zr */
		if (g->input == GW_MEMBER_RING) {
			r = f;
			c = f * zr / (zs + zr);
		} else {
			c = f;
			r = f * (zs + zr) / zr;
		}
		break;
	case GW_MEMBER_CARRIER: /* w_s = -w_r Zr / Zs */
		if (g->input == GW_MEMBER_SUN) {
			s = f;
			r = -f * zs / zr;
		} else {
			r = f;
			s = -f * zr / zs;
		}
		break;
	}
	*ws = s;
	*wr = r;
	*wc = c;
}

static void fill_orders(const struct gw_kinematics *k, double ref, struct gw_orders *o)
{
	const double aref = fabs(ref);

	if (aref == 0) {
		const double nan = NAN;
		*o = (struct gw_orders){ nan, nan, nan, nan, nan, nan, nan, nan, nan };
		return;
	}
	o->mesh = k->mesh_hz / aref;
	o->sun_fault = k->sun_fault_hz / aref;
	o->planet_fault = k->planet_fault_hz / aref;
	o->ring_fault = k->ring_fault_hz / aref;
	o->planet_pass = k->planet_pass_hz / aref;
	o->sun = k->sun_hz / ref;
	o->planet = k->planet_hz / ref;
	o->carrier = k->carrier_hz / ref;
	o->ring = k->ring_hz / ref;
}

int gw_kin_compute(const struct gw_gearbox *g, double input_hz, struct gw_kinematics *out)
{
	double ws, wr, wc;

	if (gw_gearbox_check(g, NULL) < 0 || !isfinite(input_hz))
		return -EINVAL;
	solve_speeds(g, input_hz, &ws, &wr, &wc);

	struct gw_kinematics k = {
		.input_hz = input_hz, .sun_hz = ws, .ring_hz = wr, .carrier_hz = wc,
		.sun_rel_carrier_hz = ws - wc, .ring_rel_carrier_hz = wr - wc,
	};
	/* The planet turns against the sun relative to the carrier (external mesh). */
	k.planet_rel_carrier_hz = -(ws - wc) * g->zs / g->zp;
	k.planet_hz = wc + k.planet_rel_carrier_hz;
	k.mesh_hz = fabs(ws - wc) * g->zs;
	k.sun_fault_hz = g->n_planets * k.mesh_hz / g->zs;
	k.planet_fault_hz = k.mesh_hz / g->zp;
	k.planet_fault_both_flanks_hz = 2.0 * k.planet_fault_hz;
	k.ring_fault_hz = g->n_planets * k.mesh_hz / g->zr;
	k.planet_pass_hz = g->n_planets * fabs(wc - wr);
	switch (g->held) {
	case GW_MEMBER_RING:
		k.ratio = g->input == GW_MEMBER_SUN ? wc / ws : ws / wc;
		break;
	case GW_MEMBER_SUN:
		k.ratio = g->input == GW_MEMBER_RING ? wc / wr : wr / wc;
		break;
	case GW_MEMBER_CARRIER:
		k.ratio = g->input == GW_MEMBER_SUN ? wr / ws : ws / wr;
		break;
	}
	fill_orders(&k, input_hz, &k.orders_input);
	fill_orders(&k, wc, &k.orders_carrier);
	*out = k;
	return 0;
}

static double frac(double x)
{
	double f = x - floor(x);

	return f >= 1.0 ? 0.0 : f;
}

int gw_kin_mesh_phase(const struct gw_gearbox *g, int planet, double *gamma_sun,
		      double *gamma_ring)
{
	if (planet < 0 || planet >= g->n_planets || g->n_planets < 1)
		return -EINVAL;
	const double n_over_N = (double)planet / g->n_planets;

	*gamma_sun = frac(g->zs * n_over_N);
	*gamma_ring = frac(-g->zr * n_over_N);
	return 0;
}

static double involute(double a)
{
	return tan(a) - a;
}

/* Inverse of the involute function by Newton's method (inv is monotone on [0, pi/2)). */
static double involute_inverse(double y)
{
	double a = cbrt(3.0 * y);

	for (int i = 0; i < 50; i++) {
		const double t = tan(a);
		const double step = (t - a - y) / (t * t);

		a -= step;
		if (fabs(step) < 1e-15)
			break;
	}
	return a;
}

bool gw_gearbox_equally_spaceable(const struct gw_gearbox *g)
{
	struct gw_contact c;

	if (g->n_planets < 1 || (g->zs + g->zr) % g->n_planets != 0)
		return false;
	if (g->n_planets == 1)
		return true;
	if (gw_kin_contact_ratios(g, &c) < 0)
		c.centre_sp_mm = g->module_mm * (g->zs + g->zp) / 2.0;
	const double tip_diameter = g->module_mm * (g->zp + 2.0 * (g->addendum_coeff + g->shift_planet));
	const double neighbour_distance = 2.0 * c.centre_sp_mm * sin(M_PI / g->n_planets);

	return tip_diameter < neighbour_distance;
}

int gw_kin_contact_ratios(const struct gw_gearbox *g, struct gw_contact *out)
{
	if (gw_gearbox_check(g, NULL) < 0)
		return -EINVAL;
	const double m = g->module_mm, ha = g->addendum_coeff;
	const double alpha = g->pressure_angle_deg * M_PI / 180.0;
	const double pitch_base = M_PI * m * cos(alpha);
	const double r_s = m * g->zs / 2.0, r_p = m * g->zp / 2.0, r_r = m * g->zr / 2.0;
	const double rb_s = r_s * cos(alpha), rb_p = r_p * cos(alpha), rb_r = r_r * cos(alpha);
	const double ra_s = r_s + m * (ha + g->shift_sun);
	const double ra_p = r_p + m * (ha + g->shift_planet);
	const double ra_r = r_r - m * (ha - g->shift_ring);

	if (ra_s <= rb_s || ra_p <= rb_p || ra_r <= rb_r)
		return -EINVAL;

	/* sun-planet: external mesh */
	const double inv_sp = involute(alpha) +
		2.0 * tan(alpha) * (g->shift_sun + g->shift_planet) / (g->zs + g->zp);
	const double a_sp = involute_inverse(inv_sp);
	const double c_sp = m * (g->zs + g->zp) / 2.0 * cos(alpha) / cos(a_sp);
	const double path_sp = sqrt(ra_s * ra_s - rb_s * rb_s) + sqrt(ra_p * ra_p - rb_p * rb_p) -
		c_sp * sin(a_sp);

	/* ring-planet: internal mesh */
	const double inv_rp = involute(alpha) +
		2.0 * tan(alpha) * (g->shift_ring - g->shift_planet) / (g->zr - g->zp);
	const double a_rp = involute_inverse(inv_rp);
	const double c_rp = m * (g->zr - g->zp) / 2.0 * cos(alpha) / cos(a_rp);
	const double path_rp = sqrt(ra_p * ra_p - rb_p * rb_p) - sqrt(ra_r * ra_r - rb_r * rb_r) +
		c_rp * sin(a_rp);

	*out = (struct gw_contact){
		.sun_planet = path_sp / pitch_base, .ring_planet = path_rp / pitch_base,
		.op_angle_sp_deg = a_sp * 180.0 / M_PI, .op_angle_rp_deg = a_rp * 180.0 / M_PI,
		.centre_sp_mm = c_sp, .centre_rp_mm = c_rp,
	};
	if (!(out->sun_planet >= 1.0) || !(out->ring_planet >= 1.0))
		return -EINVAL;
	return 0;
}
