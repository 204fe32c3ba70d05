/* Mesh stiffness square waves, phasing and the two defects against hand-computed values. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "conf/config.h"
#include "tvms.h"

#define STEPS 200000

static void rig(struct gw_config *cfg)
{
	gw_config_defaults(cfg);
}

/* Duty = contact ratio - 1 (1.41 and 1.62 for the rig), mean = k_min + (eps - 1)(k_max - k_min). */
static void test_duty_and_mean(void **state)
{
	struct gw_config cfg;
	struct gw_tvms t;
	char err[GW_ERR_MAX];
	uint8_t code[6];
	int dbl_s = 0, dbl_r = 0;
	double ksum = 0;

	(void)state;
	rig(&cfg);
	assert_int_equal(gw_tvms_init(&t, &cfg, 0, 0, err), 0);
	assert_true(fabs(t.eps_sp - 1.41) < 0.01 && fabs(t.eps_rp - 1.62) < 0.01);
	for (int i = 0; i < STEPS; i++) {
		const double phi = 48.0 * (i + 0.5) / STEPS; /* 48 mesh cycles */

		gw_tvms_codes(&t, phi, code);
		dbl_s += code[0] & GW_TVMS_DOUBLE;
		dbl_r += code[3] & GW_TVMS_DOUBLE;
		ksum += gw_tvms_stiffness(&t, 0, code[1]);
		assert_true((code[0] & ~GW_TVMS_DOUBLE) == 0); /* healthy: no defect bits */
	}
	assert_true(fabs((double)dbl_s / STEPS - (t.eps_sp - 1)) < 1e-3);
	assert_true(fabs((double)dbl_r / STEPS - (t.eps_rp - 1)) < 1e-3);
	assert_true(fabs(ksum / STEPS - gw_tvms_mean(&t, 0)) < 1e-3 * gw_tvms_mean(&t, 0));
	assert_true(fabs(gw_tvms_mean(&t, 0) - (2.8e8 + (t.eps_sp - 1) * 2.8e8)) < 1);
}

/* Planet n's sun mesh enters double contact at phi = Zs n / N (16/3 for planet 2), its ring
 * mesh at phi = -Zr n / N (mod 1: 1/3 for planet 2, since -65/3 = -22 + 1/3). */
static void test_planet_phasing(void **state)
{
	struct gw_config cfg;
	struct gw_tvms t;
	char err[GW_ERR_MAX];
	uint8_t a[6], b[6];

	(void)state;
	rig(&cfg);
	gw_tvms_init(&t, &cfg, 0, 0, err);
	gw_tvms_codes(&t, 16.0 / 3 - 1e-6, a);
	gw_tvms_codes(&t, 16.0 / 3 + 1e-6, b);
	assert_int_equal(a[1] & GW_TVMS_DOUBLE, 0);
	assert_int_equal(b[1] & GW_TVMS_DOUBLE, GW_TVMS_DOUBLE);
	gw_tvms_codes(&t, 1.0 / 3 - 1e-6, a);
	gw_tvms_codes(&t, 1.0 / 3 + 1e-6, b);
	assert_int_equal(a[4] & GW_TVMS_DOUBLE, 0);
	assert_int_equal(b[4] & GW_TVMS_DOUBLE, GW_TVMS_DOUBLE);
	/* planet 3: sun 32/3 = 10 + 2/3, ring -130/3 = -44 + 2/3 */
	gw_tvms_codes(&t, 2.0 / 3 + 1e-6, b);
	assert_int_equal(b[2] & GW_TVMS_DOUBLE, GW_TVMS_DOUBLE);
	assert_int_equal(b[5] & GW_TVMS_DOUBLE, GW_TVMS_DOUBLE);
}

/* The spall's 3 mm of profile at the planet's pitch point: rb 45.678 mm, arc from the base
 * 4.966 mm, roll length rb (sqrt(2 (4.966 + 1.5) / rb) - sqrt(2 (4.966 - 1.5) / rb)) =
 * 6.510 mm = 0.5444 base pitches (11.958 mm). Active once per Zp = 24 cycles on S-P1 and R-P1
 * only; at severity 1 the lost width is the whole face (20 of 20 mm): k = 0 in single
 * contact, k_min in double. */
static void test_spall(void **state)
{
	struct gw_config cfg;
	struct gw_tvms t;
	char err[GW_ERR_MAX];
	uint8_t code[6];
	int on_s = 0, on_r = 0, others = 0;

	(void)state;
	rig(&cfg);
	assert_int_equal(gw_tvms_init(&t, &cfg, 1.0, 0, err), 0);
	assert_true(fabs(t.spall_end - t.spall_start - 0.5444) < 1e-3);
	assert_true(fabs(t.spall_loss - 1.0) < 1e-12);
	for (int i = 0; i < STEPS; i++) {
		gw_tvms_codes(&t, 48.0 * (i + 0.5) / STEPS, code);
		on_s += (code[0] & GW_TVMS_SPALL) != 0;
		on_r += (code[3] & GW_TVMS_SPALL) != 0;
		for (int j = 0; j < 6; j++)
			if (j != 0 && j != 3)
				others += (code[j] & (GW_TVMS_SPALL | GW_TVMS_CRACK)) != 0;
	}
	assert_int_equal(others, 0);
	/* two events in 48 cycles, each 0.5444 cycles long */
	assert_true(fabs(on_s * 48.0 / STEPS - 2 * 0.5444) < 2e-3);
	assert_true(fabs(on_r * 48.0 / STEPS - 2 * 0.5444) < 2e-3);
	assert_true(gw_tvms_stiffness(&t, 0, GW_TVMS_SPALL) == 0.0);
	assert_true(gw_tvms_stiffness(&t, 1, GW_TVMS_SPALL | GW_TVMS_DOUBLE) == 2.8e8);
	/* severity 0.2: a fifth of the width is lost */
	gw_tvms_init(&t, &cfg, 0.2, 0, err);
	assert_true(fabs(gw_tvms_stiffness(&t, 0, GW_TVMS_SPALL) - 0.8 * 2.8e8) < 1);
}

/* The cracked sun tooth meets each planet once per Zs = 16 cycles of that planet's mesh and
 * stays eps_sp cycles: 3 events per 16 cycles over all S-Pn, none on the ring meshes. */
static void test_crack(void **state)
{
	struct gw_config cfg;
	struct gw_tvms t;
	char err[GW_ERR_MAX];
	uint8_t code[6];
	int on[6] = { 0 };

	(void)state;
	rig(&cfg);
	assert_int_equal(gw_tvms_init(&t, &cfg, 0, 1.0, err), 0);
	assert_true(t.crack_loss > 0.1 && t.crack_loss < 0.6);
	for (int i = 0; i < STEPS; i++) {
		gw_tvms_codes(&t, 48.0 * (i + 0.5) / STEPS, code);
		for (int j = 0; j < 6; j++)
			on[j] += (code[j] & GW_TVMS_CRACK) != 0;
	}
	for (int j = 0; j < 3; j++)
		assert_true(fabs(on[j] * 48.0 / STEPS - 3 * t.eps_sp) < 2e-3);
	for (int j = 3; j < 6; j++)
		assert_int_equal(on[j], 0);
	assert_true(gw_tvms_stiffness(&t, 0, GW_TVMS_CRACK) < 2.8e8);
}

/* Potential-energy pair stiffness: a few 1e8 N/m for m = 4.2 mm, b = 20 mm; falls
 * monotonically with crack depth until the crack tip reaches the sun tooth's centreline:
 * half-thickness on the base circle rb sin(pi/32 + inv 25 deg) = 30.45 sin 0.12814 = 3.891 mm,
 * reached at depth 3.891 / sin 70 deg = 4.141 mm; deeper cracks are held there. */
static void test_pe_stiffness(void **state)
{
	struct gw_config cfg;
	double prev;

	(void)state;
	rig(&cfg);
	prev = gw_tvms_pe_pair_stiffness(&cfg, 0);
	assert_true(prev > 3e8 && prev < 1.5e9);
	for (double d = 0.5; d <= 4.0; d += 0.5) {
		const double k = gw_tvms_pe_pair_stiffness(&cfg, d);

		assert_true(k < prev);
		prev = k;
	}
	assert_true(gw_tvms_pe_pair_stiffness(&cfg, 4.13) < gw_tvms_pe_pair_stiffness(&cfg, 4.0));
	assert_true(gw_tvms_pe_pair_stiffness(&cfg, 4.15) == gw_tvms_pe_pair_stiffness(&cfg, 5.0));
}

static void test_rejects(void **state)
{
	struct gw_config cfg;
	struct gw_tvms t;
	char err[GW_ERR_MAX];

	(void)state;
	rig(&cfg);
	assert_int_equal(gw_tvms_init(&t, &cfg, -1, 0, err), -EINVAL);
	assert_int_equal(gw_tvms_init(&t, &cfg, 0, NAN, err), -EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_duty_and_mean),
		cmocka_unit_test(test_planet_phasing),
		cmocka_unit_test(test_spall),
		cmocka_unit_test(test_crack),
		cmocka_unit_test(test_pe_stiffness),
		cmocka_unit_test(test_rejects),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
