/* Sideband families read without leakage (metrics.h): two lines one bin apart on an analytic
 * frame, the local mesh reference, the Hann fallback off the grid; and the model's spall and
 * crack told apart by the analysis run in-process on a short simulated recording. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "conf/config.h"
#include "dsp/analysis.h"
#include "dsp/metrics.h"
#include "dsp/ospec.h"
#include "model.h"
#include "profile.h"

static const struct gw_sideband_line *find(const struct gw_sideband_family *fam, enum gw_family f,
					   int m, int k, int j)
{
	for (size_t i = 0; i < fam[f].n_lines; i++)
		if (fam[f].line[i].m == m && fam[f].line[i].k == k && fam[f].line[i].j == j)
			return &fam[f].line[i];
	fail_msg("no line m %d k %d j %d in %s", m, k, j, gw_family_name(f));
	return NULL;
}

#define REVS 48
#define SPR 512

struct tone {
	double order, amp, phase;
};

static void synth(float *x, const struct tone *t, size_t n_tones)
{
	for (size_t i = 0; i < REVS * SPR; i++) {
		double th = (double)i / SPR, v = 0;

		for (size_t q = 0; q < n_tones; q++)
			v += t[q].amp * cos(2 * M_PI * t[q].order * th + t[q].phase);
		x[i] = (float)v;
	}
}

/* A 48-revolution frame: the sun line m 1, k -1 at 2925/48 = 60.9375 carrier orders at
 * 0.001 m/s^2, and one bin above it (2926/48, a planet-comb position: 65 + 14 Zr/Zp - 44) a
 * line of 1 m/s^2, 60 dB stronger; mesh comb 63 (3), 66 (5) and the GMF 65 (0.01). On the
 * rectangular spectrum the sun line reads its own 0.001 m/s^2; the Hann reading of the same
 * bin is the neighbour's leak, 1/2 of it (-6 dB), 54 dB too high. The local mesh reference is
 * 66 (5), not the GMF. */
static void test_one_bin_apart(void **state)
{
	const struct tone t[] = { { 2925.0 / 48, 0.001, 0.3 }, { 2926.0 / 48, 1, 1.1 },
				  { 63, 3, 0.2 }, { 66, 5, 2.0 }, { 65, 0.01, 0.7 } };
	const size_t n = REVS * SPR;
	float *x = malloc(n * sizeof *x);
	double *hann = malloc((n / 2 + 1) * sizeof *hann), *rect = malloc((n / 2 + 1) * sizeof *rect);
	struct gw_ospec *o = NULL;
	struct gw_gearbox g;
	struct gw_mesh_lines ml;
	static struct gw_sideband_family fam[GW_FAMILY_COUNT];
	double mesh_hann[GW_MAX_MESH_HARMONICS];

	(void)state;
	assert_non_null(x);
	assert_non_null(hann);
	assert_non_null(rect);
	gw_gearbox_default(&g);
	synth(x, t, sizeof t / sizeof t[0]);
	assert_int_equal(gw_ospec_new(n, &o), 0);
	gw_ospec_amplitude(o, x, hann);
	gw_ospec_amplitude_rect(o, x, rect);

	const struct gw_family_spectrum fs = { .hann = hann, .rect = rect, .n_bins = n / 2 + 1,
					       .bins_per_order = REVS, .ref_per_carrier = 1 };

	gw_metrics_families_read(&g, &fs, 1, 3, 1, &ml, fam);
	assert_float_equal(ml.ref_amp[0], 5, 1e-5);
	assert_float_equal(ml.ref_order[0], 66, 1e-12);
	assert_float_equal(ml.gmf_amp[0], 0.01, 1e-6);

	const struct gw_sideband_line *l = find(fam, GW_FAMILY_SUN, 1, -1, 0);

	print_message("sun line %.4f: rect %.6g, Hann bin %.6g\n", l->carrier_order, l->amp,
		      hann[2925]);
	assert_float_equal(l->carrier_order, 60.9375, 1e-12);
	assert_true(l->on_bin);
	assert_false(l->shared);
	assert_float_equal(l->amp, 0.001, 1e-6);
	assert_float_equal(l->db_re_mesh, 20 * log10(0.001 / 5), 0.01);
	/* the only sun energy: the exclusive level is this line re the mesh reference */
	assert_float_equal(fam[GW_FAMILY_SUN].excl_db_re_mesh, 20 * log10(0.001 / 5), 0.01);
	/* every other family reads nothing at its lines (no line of theirs sits in these bins) */
	assert_true(fam[GW_FAMILY_PLANET].db_re_mesh < -100);
	/* the mesh comb itself is the pp family: 63 and 66 at -4.4 and 0 dB */
	assert_float_equal(find(fam, GW_FAMILY_PP, 1, -1, -2)->db_re_mesh, 20 * log10(3.0 / 5),
			   0.001);
	assert_float_equal(find(fam, GW_FAMILY_PP, 1, 1, 1)->db_re_mesh, 0, 0.001);
	/* 2 Zr/Zs = 3 Zr/Zp: the sun line k 2 and the planet line k 3 share 73.125 */
	assert_true(find(fam, GW_FAMILY_SUN, 1, 2, 0)->shared);
	assert_true(find(fam, GW_FAMILY_PLANET, 1, 3, 0)->shared);
	assert_false(find(fam, GW_FAMILY_PLANET, 1, 1, 0)->shared);

	/* the Hann-only reading leaks the neighbour into the sun line: -6 dB of 1 m/s^2 */
	gw_metrics_families(&g, hann, n / 2 + 1, REVS, 1, 1, 3, 1, mesh_hann, fam);
	l = find(fam, GW_FAMILY_SUN, 1, -1, 0);
	assert_false(l->on_bin);
	assert_float_equal(mesh_hann[0], 0.01, 1e-4);
	assert_true(l->amp > 0.4);

	/* a frame of 47.5 revolutions puts the lines between bins: the Hann reading is used */
	const struct gw_family_spectrum off = { .hann = hann, .rect = rect, .n_bins = n / 2 + 1,
						.bins_per_order = 47.5, .ref_per_carrier = 1 };

	gw_metrics_families_read(&g, &off, 1, 3, 1, &ml, fam);
	assert_false(find(fam, GW_FAMILY_SUN, 1, -1, 0)->on_bin);

	gw_ospec_free(o);
	free(x);
	free(hann);
	free(rect);
}

/* The model's planet spall and sun crack through the whole analysis (tacho, order tracking,
 * block spectra): 890 rpm, 600 N m, 8192 Hz, the shipped configuration, one 48-revolution
 * block. The spall's planet family stands far above the sun family's exclusive lines, the
 * crack's sun family far above the planet family's exclusive lines. With a Hann reading and the
 * GMF as reference the spall read sb_sun_excl_db = +19.7 dB, above its planet family (-9). */
struct levels {
	int blocks;
	double sun_excl, planet_excl, planet, sun, pp;
};

static void on_result(const struct gw_analysis_result *r, void *user)
{
	struct levels *lv = user;
	const struct gw_sideband_family *f = r->accel[0].family;

	if (lv->blocks++)
		return;
	lv->sun_excl = f[GW_FAMILY_SUN].excl_db_re_mesh;
	lv->planet_excl = f[GW_FAMILY_PLANET].excl_db_re_mesh;
	lv->sun = f[GW_FAMILY_SUN].db_re_mesh;
	lv->planet = f[GW_FAMILY_PLANET].db_re_mesh;
	lv->pp = f[GW_FAMILY_PP].db_re_mesh;
}

static void run_model(const struct gw_config *cfg, enum gw_condition cond, struct levels *lv)
{
	char err[GW_ERR_MAX];
	struct gw_profile *p = NULL;
	struct gw_sim_opts so;
	struct gw_analysis_opts ao;
	struct gw_model *m = NULL;
	struct gw_analysis *a = NULL;
	enum { CHUNK = 4096 };
	static float buf[CHUNK * 8];

	memset(lv, 0, sizeof *lv);
	assert_int_equal(gw_profile_parse("steady:890", &p, err), 0);
	gw_sim_opts_default(&so);
	so.profile = p;
	so.condition = cond;
	so.rate_hz = 8192;
	if (gw_model_new(cfg, &so, &m, err) < 0)
		fail_msg("%s", err);
	const size_t nch = gw_model_channels(m);

	assert_true(nch <= 8);
	gw_analysis_opts_default(&ao, &cfg->analysis);
	ao.on_result = on_result;
	ao.user = lv;
	struct gw_rig rig = gw_config_rig(cfg);
	assert_int_equal(gw_analysis_new(&rig, so.rate_hz, &ao, &a), 0);
	/* one block: 48 carrier revolutions (16.4 s) after the tacho locks */
	while (!lv->blocks && gw_model_time_s(m) < 20) {
		assert_int_equal(gw_model_run(m, buf, CHUNK), 0);
		assert_int_equal(gw_analysis_push(a, buf, CHUNK, nch), 0);
	}
	print_message("%-7s sun %6.1f excl %6.1f, planet %6.1f excl %6.1f, pp %5.1f dB re mesh "
		      "(%.1f s)\n",
		      gw_condition_name(cond), lv->sun, lv->sun_excl, lv->planet, lv->planet_excl,
		      lv->pp, gw_model_time_s(m));
	assert_int_equal(lv->blocks, 1);
	gw_analysis_free(a);
	gw_model_free(m);
	gw_profile_free(p);
}

static void test_model_spall_vs_crack(void **state)
{
	static struct gw_config cfg;
	char err[GW_ERR_MAX];
	struct levels spall, crack;

	(void)state;
	if (gw_config_load("etc/gearwatch.conf", &cfg, err) < 0)
		fail_msg("%s", err);
	run_model(&cfg, GW_COND_SPALL, &spall);
	run_model(&cfg, GW_COND_CRACK, &crack);
	/* the mesh reference is the planet-pass comb's strongest line: pp near 0 dB, not +48 */
	assert_true(spall.pp < 6 && crack.pp < 6);
	/* the shipped (planar) model, one ring-side flank spalled: planet-only lines -52.3 dB re
	 * the mesh, 23 dB above the sun-only ones; the crack's sun-only lines -38.7 dB, 23.8 dB
	 * above the planet-only ones (the torsional model, whose spall takes both flanks, was
	 * held to -30 and 30, -35 and 25) */
	assert_true(spall.planet_excl > -56);
	assert_true(spall.planet_excl > spall.sun_excl + 18);
	assert_true(crack.sun_excl > -42);
	assert_true(crack.sun_excl > crack.planet_excl + 18);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_one_bin_apart),
		cmocka_unit_test(test_model_spall_vs_crack),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
