/* Planetary stage kinematics: shaft, mesh and fault frequencies, mesh phasing, contact ratios.
 *
 * A simple planetary stage (sun, N identical planets on a carrier, ring) with one member held
 * follows Willis' equation (w_s - w_c) / (w_r - w_c) = -Zr/Zs. Frequencies are signed (the
 * input turns positive); the mesh and fault frequencies are magnitudes.
 * Fault frequencies are those a ring-mounted sensor sees (docs/theory.md §2):
 *   sun local fault    N * f_m / Zs      (each of the N planets meets the damaged sun tooth)
 *   planet local fault f_m / Zp          (once per mesh; 2 f_m / Zp counting both flanks)
 *   ring local fault   N * f_m / Zr
 *   planet pass        N * |f_c - f_r|
 * All functions are pure; they return 0 or a negative errno and never print. */
#ifndef GW_KINEMATICS_H
#define GW_KINEMATICS_H

#include <stdbool.h>

#include "base/err.h"

enum gw_member { GW_MEMBER_SUN, GW_MEMBER_RING, GW_MEMBER_CARRIER };

/* "sun" / "ring" / "carrier" <-> enum; parse returns -EINVAL for anything else. */
int gw_member_parse(const char *name, enum gw_member *out);
const char *gw_member_name(enum gw_member m);

struct gw_gearbox {
	int zs, zp, zr;              /* teeth of sun, each planet, ring */
	int n_planets;
	double module_mm;
	double pressure_angle_deg;
	double addendum_coeff;       /* h_a* (1.0 = standard full depth) */
	double shift_sun, shift_planet, shift_ring; /* profile-shift coefficients x */
	double face_width_mm;
	enum gw_member held, input;  /* output is the third member */
};

/* The shipped rig (docs/theory.md §1): 16/24/65, 3 planets, m 4.2 mm, 25°, ring held, sun in. */
void gw_gearbox_default(struct gw_gearbox *g);

/* 0 if the tooth counts can form a planetary stage (Zr > Zp, concentric within what profile
 * shift can absorb, |Zr - Zs - 2 Zp| <= 2), held != input; -EINVAL otherwise, with a reason. */
int gw_gearbox_check(const struct gw_gearbox *g, const char **why);

/* Equal spacing needs (Zs + Zr) / N to be an integer (assembly condition) and neighbouring
 * planets' tip circles not to overlap. */
bool gw_gearbox_equally_spaceable(const struct gw_gearbox *g);

/* Everything the configuration's [gearbox] must satisfy: gw_gearbox_check, equal spacing,
 * contact ratios of at least 1. 0, or -EINVAL with c naming the keys at fault. */
int gw_gearbox_validate(const struct gw_gearbox *g, struct gw_check *c);

/* Orders of every characteristic frequency with respect to one reference shaft. */
struct gw_orders {
	double mesh, sun_fault, planet_fault, ring_fault, planet_pass;
	double sun, planet, carrier, ring; /* shaft speeds (absolute, signed) */
};

struct gw_kinematics {
	double input_hz;
	double sun_hz, ring_hz, carrier_hz;     /* absolute, signed */
	double planet_hz;                        /* absolute spin of a planet, signed */
	double sun_rel_carrier_hz, planet_rel_carrier_hz, ring_rel_carrier_hz; /* signed */
	double mesh_hz;
	double sun_fault_hz, planet_fault_hz, planet_fault_both_flanks_hz, ring_fault_hz;
	double planet_pass_hz;
	double ratio;                            /* output speed / input speed */
	struct gw_orders orders_input;           /* w.r.t. the input shaft */
	struct gw_orders orders_carrier;         /* w.r.t. the carrier; NaN when it is held */
};

/* input_hz: input shaft frequency (rpm / 60). */
int gw_kin_compute(const struct gw_gearbox *g, double input_hz, struct gw_kinematics *out);

/* Mesh phase of planet n (0-based) at the sun and ring meshes, as a fraction of one mesh
 * period in [0, 1), for equally spaced planets psi_n = 2 pi n / N (Parker & Lin 2004):
 *   gamma_sn = frac(Zs * n / N),  gamma_rn = frac(-Zr * n / N). */
int gw_kin_mesh_phase(const struct gw_gearbox *g, int planet, double *gamma_sun,
		      double *gamma_ring);

struct gw_contact {
	double sun_planet, ring_planet;          /* transverse contact ratios */
	double op_angle_sp_deg, op_angle_rp_deg; /* operating pressure angles */
	double centre_sp_mm, centre_rp_mm;       /* operating centre distances */
};

/* Involute geometry with profile shift: operating pressure angle from
 * inv a' = inv a + 2 tan a (x1 +/- x2) / (z1 +/- z2), tip radii r + m (h_a* + x) (external) and
 * r - m (h_a* - x) (ring), then eps = (path of contact) / (base pitch). -EINVAL when a tip
 * circle falls inside its base circle or the ratio is below 1. */
int gw_kin_contact_ratios(const struct gw_gearbox *g, struct gw_contact *out);

#endif
