/* Kinematics against docs/theory.md §2 and hand-computed gearboxes. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "dsp/kinematics.h"

#define assert_rel(actual, expected, rel)                                                      \
	do {                                                                                   \
		double a_ = (actual), e_ = (expected);                                         \
		if (!(fabs(a_ - e_) <= (rel) * fabs(e_)))                                      \
			fail_msg("%s = %.12g, expected %.12g (rel %g)", #actual, a_, e_, (rel)); \
	} while (0)

/* The shipped rig at 890 rpm: every value computed from the closed forms of docs/theory.md §2. */
static void test_rig_890rpm(void **state)
{
	struct gw_gearbox g;
	struct gw_kinematics k;
	const double fs = 890.0 / 60.0, fc = fs * 16.0 / 81.0, fm = 65.0 * fc;

	(void)state;
	gw_gearbox_default(&g);
	assert_int_equal(gw_kin_compute(&g, fs, &k), 0);
	assert_rel(k.carrier_hz, fc, 1e-12);
	assert_rel(k.carrier_hz, 2.930041152, 1e-6);
	assert_rel(k.mesh_hz, 190.4526749, 1e-6);
	assert_rel(k.mesh_hz, 16.0 * (fs - fc), 1e-12);
	assert_rel(k.sun_rel_carrier_hz, 11.90329218, 1e-6);
	assert_rel(k.planet_rel_carrier_hz, -7.935528121, 1e-6);
	assert_rel(k.planet_hz, -5.005486968, 1e-6);
	assert_rel(k.sun_fault_hz, 35.70987654, 1e-6);
	assert_rel(k.planet_fault_hz, 7.935528121, 1e-6);
	assert_rel(k.planet_fault_both_flanks_hz, 15.87105624, 1e-6);
	assert_rel(k.ring_fault_hz, 8.790123457, 1e-6);
	assert_rel(k.planet_pass_hz, 8.790123457, 1e-6);
	assert_rel(k.ratio, 16.0 / 81.0, 1e-12);
	assert_true(k.ring_hz == 0.0);
	(void)fm;

	/* orders w.r.t. the carrier */
	assert_rel(k.orders_carrier.mesh, 65.0, 1e-9);
	assert_rel(k.orders_carrier.sun_fault, 12.1875, 1e-9);
	assert_rel(k.orders_carrier.planet_fault, 65.0 / 24.0, 1e-9);
	assert_rel(k.orders_carrier.ring_fault, 3.0, 1e-9);
	assert_rel(k.orders_carrier.planet_pass, 3.0, 1e-9);
	assert_rel(k.orders_carrier.sun, 5.0625, 1e-9);
	/* orders w.r.t. the input: carrier orders times Zs / (Zs + Zr) */
	assert_rel(k.orders_input.mesh, 65.0 * 16.0 / 81.0, 1e-9);
	assert_rel(k.orders_input.mesh, 12.83950617, 1e-6);
	assert_rel(k.orders_input.carrier, 0.1975308642, 1e-6);
}

/* Zs 20, Zp 30, Zr 80, 4 planets, ring held, sun in at 1200 rpm (20 Hz), by hand:
 * f_c = 20 * 20/100 = 4 Hz, f_m = 80 * 4 = 320 Hz, sun fault 4 * 320 / 20 = 64 Hz,
 * planet fault 320 / 30 = 10.667 Hz, ring fault 4 * 320 / 80 = 16 Hz, planet pass 16 Hz,
 * planet absolute 4 - 320/30 = -6.667 Hz. */
static void test_second_gearbox(void **state)
{
	struct gw_gearbox g = { .zs = 20, .zp = 30, .zr = 80, .n_planets = 4, .module_mm = 3,
				.pressure_angle_deg = 20, .addendum_coeff = 1,
				.held = GW_MEMBER_RING, .input = GW_MEMBER_SUN };
	struct gw_kinematics k;

	(void)state;
	assert_int_equal(gw_gearbox_check(&g, NULL), 0);
	assert_true(gw_gearbox_equally_spaceable(&g));
	assert_int_equal(gw_kin_compute(&g, 20.0, &k), 0);
	assert_rel(k.carrier_hz, 4.0, 1e-12);
	assert_rel(k.mesh_hz, 320.0, 1e-12);
	assert_rel(k.sun_fault_hz, 64.0, 1e-12);
	assert_rel(k.planet_fault_hz, 32.0 / 3.0, 1e-12);
	assert_rel(k.ring_fault_hz, 16.0, 1e-12);
	assert_rel(k.planet_pass_hz, 16.0, 1e-12);
	assert_rel(k.planet_hz, 4.0 - 32.0 / 3.0, 1e-12);
	assert_rel(k.orders_carrier.mesh, 80.0, 1e-12);
	assert_rel(k.orders_input.mesh, 16.0, 1e-12);
}

/* Sun held, ring driven at 10 Hz, carrier out: f_c = 10 * 65/81 = 8.0247 Hz,
 * f_m = Zr |f_r - f_c| = Zs f_c = 128.395 Hz, sun fault N f_m / Zs = 3 f_c = 24.074 Hz,
 * planet pass N |f_c - f_r| = 3 * 10 * 16/81 = 5.926 Hz. */
static void test_sun_held(void **state)
{
	struct gw_gearbox g;
	struct gw_kinematics k;

	(void)state;
	gw_gearbox_default(&g);
	g.held = GW_MEMBER_SUN;
	g.input = GW_MEMBER_RING;
	assert_int_equal(gw_kin_compute(&g, 10.0, &k), 0);
	assert_rel(k.carrier_hz, 650.0 / 81.0, 1e-12);
	assert_true(k.sun_hz == 0.0);
	assert_rel(k.mesh_hz, 16.0 * 650.0 / 81.0, 1e-12);
	assert_rel(k.mesh_hz, 65.0 * (10.0 - 650.0 / 81.0), 1e-12);
	assert_rel(k.sun_fault_hz, 3.0 * 650.0 / 81.0, 1e-12);
	assert_rel(k.planet_pass_hz, 3.0 * 160.0 / 81.0, 1e-12);
	assert_rel(k.ratio, 65.0 / 81.0, 1e-12);
	assert_rel(k.orders_carrier.mesh, 16.0, 1e-12);
}

/* Carrier held (a star gear): carrier orders do not exist. */
static void test_carrier_held(void **state)
{
	struct gw_gearbox g;
	struct gw_kinematics k;

	(void)state;
	gw_gearbox_default(&g);
	g.held = GW_MEMBER_CARRIER;
	assert_int_equal(gw_kin_compute(&g, 10.0, &k), 0);
	assert_rel(k.ring_hz, -10.0 * 16.0 / 65.0, 1e-12);
	assert_rel(k.mesh_hz, 160.0, 1e-12);
	assert_true(isnan(k.orders_carrier.mesh));
	assert_rel(k.orders_input.mesh, 16.0, 1e-12);
}

/* Unshifted full-depth teeth, by hand (see etc/gearwatch.conf): sun-planet
 * (sqrt(37.8^2-30.4524^2) + sqrt(54.6^2-45.6786^2) - 84 sin 25°) / (pi 4.2 cos 25°) = 1.4054,
 * ring-planet (29.9108 - sqrt(132.3^2-123.7127^2) + 86.1 sin 25°) / 11.9585 = 1.6228. */
static void test_contact_ratio(void **state)
{
	struct gw_gearbox g;
	struct gw_contact c;

	(void)state;
	gw_gearbox_default(&g);
	assert_int_equal(gw_kin_contact_ratios(&g, &c), 0);
	assert_rel(c.sun_planet, 1.4054, 2e-4);
	assert_rel(c.ring_planet, 1.6228, 2e-4);
	assert_rel(c.op_angle_sp_deg, 25.0, 1e-9);
	assert_rel(c.centre_sp_mm, 84.0, 1e-9);
	assert_rel(c.centre_rp_mm, 86.1, 1e-9);

	/* A positive shift on sun and planet raises the operating angle of the external mesh:
	 * inv a' = inv 25° + 2 tan 25° (0.5)/40 -> a' = 27.71°, a' from a cos a / cos a'. */
	g.shift_sun = 0.25;
	g.shift_planet = 0.25;
	assert_int_equal(gw_kin_contact_ratios(&g, &c), 0);
	assert_true(fabs(c.op_angle_sp_deg - 27.71) < 0.01);
	assert_rel(c.centre_sp_mm, 84.0 * cos(25.0 * M_PI / 180) / cos(c.op_angle_sp_deg * M_PI / 180),
		   1e-12);
	/* Addenda so short that the path of contact is shorter than a base pitch. */
	gw_gearbox_default(&g);
	g.addendum_coeff = 0.5;
	assert_int_equal(gw_kin_contact_ratios(&g, &c), -EINVAL);
}

static void test_mesh_phase(void **state)
{
	struct gw_gearbox g;
	double gs, gr;

	(void)state;
	gw_gearbox_default(&g);
	assert_int_equal(gw_kin_mesh_phase(&g, 0, &gs, &gr), 0);
	assert_true(gs == 0.0 && gr == 0.0);
	/* 16 * 1/3 = 5.333 -> 1/3; -65/3 = -21.667 -> 1/3 */
	assert_int_equal(gw_kin_mesh_phase(&g, 1, &gs, &gr), 0);
	assert_rel(gs, 1.0 / 3.0, 1e-12);
	assert_rel(gr, 1.0 / 3.0, 1e-12);
	/* 32/3 -> 2/3, -130/3 = -43.333 -> 2/3 */
	assert_int_equal(gw_kin_mesh_phase(&g, 2, &gs, &gr), 0);
	assert_rel(gs, 2.0 / 3.0, 1e-12);
	assert_rel(gr, 2.0 / 3.0, 1e-12);
	assert_int_equal(gw_kin_mesh_phase(&g, 3, &gs, &gr), -EINVAL);
	/* 4 planets on 20/30/80: 20 n/4 and -80 n/4 are whole: all in phase */
	g = (struct gw_gearbox){ .zs = 20, .zp = 30, .zr = 80, .n_planets = 4 };
	for (int n = 0; n < 4; n++) {
		assert_int_equal(gw_kin_mesh_phase(&g, n, &gs, &gr), 0);
		assert_true(gs == 0.0 && gr == 0.0);
	}
}

static void test_geometry_checks(void **state)
{
	struct gw_gearbox g;
	const char *why = NULL;

	(void)state;
	gw_gearbox_default(&g);
	assert_int_equal(gw_gearbox_check(&g, &why), 0);
	assert_true(gw_gearbox_equally_spaceable(&g));
	g.zr = 70; /* 70 - 16 - 48 = 6: no profile shift bridges that */
	assert_int_equal(gw_gearbox_check(&g, &why), -EINVAL);
	assert_non_null(why);
	gw_gearbox_default(&g);
	g.n_planets = 4; /* 81 / 4 is not whole */
	assert_false(gw_gearbox_equally_spaceable(&g));
	gw_gearbox_default(&g);
	g.n_planets = 9; /* 81 / 9 is whole, but nine 109 mm planets on a 168 mm circle collide */
	assert_false(gw_gearbox_equally_spaceable(&g));
	gw_gearbox_default(&g);
	g.input = GW_MEMBER_RING; /* held ring cannot be the input */
	assert_int_equal(gw_gearbox_check(&g, &why), -EINVAL);
	assert_int_equal(gw_member_parse("carrier", &g.held), 0);
	assert_int_equal(g.held, GW_MEMBER_CARRIER);
	assert_int_equal(gw_member_parse("planet", &g.held), -EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_rig_890rpm),    cmocka_unit_test(test_second_gearbox),
		cmocka_unit_test(test_sun_held),      cmocka_unit_test(test_carrier_held),
		cmocka_unit_test(test_contact_ratio), cmocka_unit_test(test_mesh_phase),
		cmocka_unit_test(test_geometry_checks),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
