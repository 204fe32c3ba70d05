/* The rig model end to end: statics by hand, modes, spectral lines at the kinematic orders,
 * fault families growing with severity, a bounded run-up, determinism. Steady runs use 1400
 * samples per carrier revolution (4102 Hz at 890 rpm) so that the order spectrum of
 * gw_test_spectrum.h is exact. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "conf/config.h"
#include "gw_test_spectrum.h"
#include "model.h"
#include "profile.h"

#define RPM 890.0
#define FC (RPM / 60.0 * 16.0 / 81.0)   /* carrier, 2.930 Hz */
#define PER_REV 1400
#define SKIP_S 0.5                       /* start transient, decays in < 0.1 s */

static struct gw_config cfg;

static int setup(void **state)
{
	char err[GW_ERR_MAX];

	(void)state;
	/* the shipped configuration, so that the test checks what users run */
	if (gw_config_load("etc/gearwatch.conf", &cfg, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return -1;
	}
	return 0;
}

static struct gw_model *make_with(const struct gw_config *config, const char *profile_spec,
				  enum gw_condition c, double sev, double rate,
				  struct gw_profile **p)
{
	char err[GW_ERR_MAX];
	struct gw_sim_opts o;
	struct gw_model *m;

	assert_int_equal(gw_profile_parse(profile_spec, p, err), 0);
	gw_sim_opts_default(&o);
	o.model = GW_MODEL_TORSIONAL; /* this file tests the torsional model */
	o.profile = *p;
	o.condition = c;
	o.spall_severity = o.crack_severity = sev;
	o.rate_hz = rate;
	if (gw_model_new(config, &o, &m, err) < 0)
		fail_msg("%s", err);
	return m;
}

static struct gw_model *make(const char *profile_spec, enum gw_condition c, double sev,
			     double rate, struct gw_profile **p)
{
	return make_with(&cfg, profile_spec, c, sev, rate, p);
}

/* Channel 0 (ring_a) over `revs` carrier revolutions after the transient. */
static void spectrum_with(const struct gw_config *config, enum gw_condition c, double sev,
			  double revs, struct gw_order_spectrum *s)
{
	struct gw_profile *p;
	struct gw_model *m = make_with(config, "steady:890", c, sev, PER_REV * FC, &p);
	const size_t nc = gw_model_channels(m), skip = (size_t)(SKIP_S * PER_REV * FC);
	const size_t n = (size_t)lround(revs * PER_REV);
	float *buf = malloc((skip + n) * nc * sizeof *buf);
	double *x = malloc(n * sizeof *x);

	assert_non_null(buf);
	assert_non_null(x);
	assert_int_equal(gw_model_run(m, buf, skip + n), 0);
	for (size_t i = 0; i < n; i++)
		x[i] = buf[(skip + i) * nc];
	assert_int_equal(gw_order_spectrum_compute(x, n, revs, s), 0);
	free(buf);
	free(x);
	gw_model_free(m);
	gw_profile_free(p);
}

static void steady_spectrum(enum gw_condition c, double sev, double revs,
			    struct gw_order_spectrum *s)
{
	spectrum_with(&cfg, c, sev, revs, s);
}

static double mesh_line(const struct gw_order_spectrum *s)
{
	double ref = 0;

	for (int o = 60; o <= 70; o++)
		if (gw_order_amp(s, o) > ref)
			ref = gw_order_amp(s, o);
	return ref;
}

static double db(double a, double ref)
{
	return 20.0 * log10(a / ref + 1e-300);
}

/* All 600 N m on the test ring go through its three ring meshes (the arm adds no stiffness):
 * F = T / (N rb_r) = 600 / (3 * 0.5 * 4.2e-3 * 65 * cos 25 deg) = 1616.67 N each; the planets'
 * torque balance makes each sun mesh force the same. Deflections F / k_mean with
 * k_mean = k_min + (eps - 1)(k_max - k_min). */
static void test_static_deflection(void **state)
{
	struct gw_config exact = cfg;
	struct gw_profile *p;
	struct gw_model *m;
	struct gw_contact c;
	double q[GW_MODEL_MAX_DOF], ds[3], dr[3];
	const double rb_r = 0.5 * 4.2e-3 * 65 * cos(25 * M_PI / 180), f = 600 / (3 * rb_r);

	(void)state;
	exact.model.planet1_position_error_um = 0;
	m = make_with(&exact, "steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	assert_true(fabs(f - 1616.67) < 0.01);
	gw_kin_contact_ratios(&cfg.gearbox, &c);
	assert_int_equal(gw_model_static(m, q), 0);
	gw_model_mesh_deflections(m, q, 0, ds, dr);
	const double k_sp = 2.8e8 + (c.sun_planet - 1) * 2.8e8;
	const double k_rp = 2.8e8 + (c.ring_planet - 1) * 2.8e8;

	for (int n = 0; n < 3; n++) {
		assert_true(fabs(dr[n] - f / k_rp) < 1e-6 * f / k_rp);
		assert_true(fabs(ds[n] - f / k_sp) < 1e-6 * f / k_sp);
	}
	/* the reaction stage carries the same torque back: the same mesh forces, opposite sign */
	gw_model_mesh_deflections(m, q, 1, ds, dr);
	for (int n = 0; n < 3; n++)
		assert_true(fabs(dr[n] + f / k_rp) < 1e-6 * f / k_rp);
	gw_model_free(m);
	gw_profile_free(p);

	/* planet 1's pin 1 um ahead (the shipped default) unloads it; the three ring meshes
	 * still carry the whole torque, and planets 2 and 3 share the rest equally */
	m = make("steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	assert_int_equal(gw_model_static(m, q), 0);
	gw_model_mesh_deflections(m, q, 0, ds, dr);
	assert_true(fabs(k_rp * (dr[0] + dr[1] + dr[2]) - 3 * f) < 1e-6 * f);
	assert_true(dr[0] < 0.9 * f / k_rp && dr[0] > 0.7 * f / k_rp);
	assert_true(fabs(dr[1] - dr[2]) < 1e-9 * dr[1]);
	assert_true(fabs(k_sp * ds[0] - k_rp * dr[0]) < 1e-6 * f);
	gw_model_free(m);
	gw_profile_free(p);
}

/* 12 DOF, all modes well above zero (no rigid-body drift), energy shares sum to 1. */
static void test_modes(void **state)
{
	struct gw_profile *p;
	struct gw_model *m = make("steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	double hz[GW_MODEL_MAX_DOF], share[GW_MODEL_MAX_DOF * GW_MODEL_MAX_DOF];
	const size_t n = gw_model_dof(m);

	(void)state;
	assert_int_equal(n, 12);
	assert_int_equal(gw_model_modes(m, hz, share), 0);
	assert_true(hz[0] > 10.0);
	for (size_t j = 0; j < n; j++) {
		double sum = 0;

		if (j)
			assert_true(hz[j] >= hz[j - 1]);
		for (size_t i = 0; i < n; i++)
			sum += share[j * n + i];
		assert_true(fabs(sum - 1) < 1e-9);
	}
	assert_true(fabs(gw_model_max_mode_hz(m) - hz[n - 1]) < 1e-9);
	/* the step honours steps_per_mode_period and divides the output period */
	assert_true(gw_model_step_s(m) * hz[n - 1] <= 1.0 / cfg.model.steps_per_mode_period);
	assert_true(fabs(gw_model_step_s(m) * gw_model_substeps(m) * 51200 - 1) < 1e-12);
	gw_model_free(m);
	gw_profile_free(p);
}

/* Healthy at 890 rpm: the mesh family around f_m = 190.45 Hz (carrier order 65). The ring
 * sensor's planet-pass window keeps only orders m Zr + k that are multiples of N = 3
 * (docs/theory.md §3): the strongest lines at 63 and 66 (184.6 and 193.4 Hz), spaced by the
 * planet-pass frequency 3 f_c = 8.79 Hz, while the GMF itself cancels; no line off the
 * integer orders (no fault family). */
static void test_baseline_lines(void **state)
{
	struct gw_config exact = cfg;
	struct gw_order_spectrum s;

	(void)state;
	exact.model.planet1_position_error_um = 0; /* equally spaced, equally loaded planets */
	spectrum_with(&exact, GW_COND_HEALTHY, 0, 16, &s);
	const double ref = mesh_line(&s);

	assert_true(ref == gw_order_amp(&s, 66) || ref == gw_order_amp(&s, 63));
	assert_true(db(gw_order_amp(&s, 63), ref) > -6 && db(gw_order_amp(&s, 66), ref) > -6);
	assert_true(fabs(66 * FC - 193.38) < 0.01 && fabs(65 * FC - 190.45) < 0.01);
	assert_true(db(gw_order_amp(&s, 65), ref) < -60);      /* GMF cancelled */
	for (int o = 55; o <= 75; o++)
		if (o % 3 != 0)
			assert_true(db(gw_order_amp(&s, o), ref) < -60); /* not a multiple of N */
	/* the second mesh harmonic family (around order 130) is there too */
	assert_true(db(fmax(gw_order_amp(&s, 129), gw_order_amp(&s, 132)), ref) > -40);
	/* nothing between the integer orders */
	for (long k = 40 * 16; k <= 90 * 16; k++)
		if (k % 16)
			assert_true(db(gw_order_amp(&s, k / 16.0), ref) < -100);
	gw_order_spectrum_free(&s);

	/* with planet 1 off position (the default 1 um) the symmetry breaks: the GMF and the
	 * other integer orders appear, still nothing between them */
	steady_spectrum(GW_COND_HEALTHY, 0, 16, &s);
	assert_true(db(gw_order_amp(&s, 65), mesh_line(&s)) > -70);
	assert_true(db(gw_order_amp(&s, 64), mesh_line(&s)) > -80);
	for (long k = 40 * 16; k <= 90 * 16; k++)
		if (k % 16)
			assert_true(db(gw_order_amp(&s, k / 16.0), mesh_line(&s)) < -100);
	gw_order_spectrum_free(&s);
}

struct family {
	double planet_db, sun_db;
};

/* revs: 48 puts both families on bins (the sun-planet hunting period); 24 is the period of a
 * spalled run (planet only), 16 of a cracked one (sun only): the other family then has no bin
 * and reads as absent, so cross-checks use 48. */
static struct family families(enum gw_condition c, double sev, double revs)
{
	struct gw_order_spectrum s;
	struct family f;
	double sum;

	steady_spectrum(c, sev, revs, &s);
	const double ref = mesh_line(&s);

	gw_test_comb_level(&s, GW_TEST_COMB_PLANET, 40, 90, ref, &f.planet_db, &sum);
	gw_test_comb_level(&s, GW_TEST_COMB_SUN, 40, 90, ref, &f.sun_db, &sum);
	gw_order_spectrum_free(&s);
	return f;
}

/* Spall on planet 1: the planet-fault family (m Zr + k Zr/Zp + j) appears and grows with
 * severity; the sun-only lines stay absent. Crack on the sun: the sun-fault family, not the
 * planet's. Healthy has neither. */
static void test_fault_families(void **state)
{
	(void)state;
	const struct family h = families(GW_COND_HEALTHY, 0, 48);
	const struct family s2 = families(GW_COND_SPALL, 0.2, 24);
	const struct family s10 = families(GW_COND_SPALL, 1.0, 48);
	const struct family c2 = families(GW_COND_CRACK, 0.2, 16);
	const struct family c10 = families(GW_COND_CRACK, 1.0, 48);

	assert_true(h.planet_db < -100 && h.sun_db < -100);
	assert_true(s2.planet_db > -70 && s10.planet_db > s2.planet_db + 6);
	assert_true(s10.sun_db < -100);
	assert_true(c2.sun_db > -80 && c10.sun_db > c2.sun_db + 6);
	assert_true(c10.planet_db < -100);
}

/* 0 -> 1000 rpm in 2 s: finite and bounded (below the steady 1000 rpm peak times 3), and the
 * tacho gives one rising edge per input revolution: 1000/60 * 2 / 2 = 16.7 revolutions. */
static void test_runup(void **state)
{
	struct gw_profile *p, *q;
	const double rate = 8192;
	struct gw_model *m = make("ramp:0:1000:2", GW_COND_SPALL, 1.0, rate, &p);
	struct gw_model *ms = make("steady:1000", GW_COND_SPALL, 1.0, rate, &q);
	const size_t nc = gw_model_channels(m), n = (size_t)(2 * rate);
	float *buf = malloc(n * nc * sizeof *buf), *ref = malloc(n * nc * sizeof *ref);
	double peak = 0, peak_steady = 0;
	int edges = 0;

	(void)state;
	assert_int_equal(nc, 3);
	assert_int_equal(gw_model_run(m, buf, n), 0);
	assert_int_equal(gw_model_run(ms, ref, n), 0);
	for (size_t i = 0; i < n; i++) {
		assert_true(isfinite(buf[i * nc]) && isfinite(buf[i * nc + 1]));
		peak = fmax(peak, fabs(buf[i * nc]));
		if (i > rate / 2)
			peak_steady = fmax(peak_steady, fabs(ref[i * nc]));
		assert_true(buf[i * nc + 2] >= 0 && buf[i * nc + 2] <= 5);
		if (i && buf[(i - 1) * nc + 2] < 2.5 && buf[i * nc + 2] >= 2.5)
			edges++;
	}
	assert_true(peak > 0 && peak < 3 * peak_steady);
	/* the pulse at angle 0 is high at t = 0 and not counted: edges at revolutions 1..16 */
	assert_int_equal(edges, 16);
	free(buf);
	free(ref);
	gw_model_free(m);
	gw_model_free(ms);
	gw_profile_free(p);
	gw_profile_free(q);
}

static void run_noisy(uint64_t seed, double noise, float *buf, size_t n)
{
	char err[GW_ERR_MAX];
	struct gw_profile *p;
	struct gw_sim_opts o;
	struct gw_model *m;

	gw_profile_parse("steady:890", &p, err);
	gw_sim_opts_default(&o);
	o.model = GW_MODEL_TORSIONAL; /* this file tests the torsional model */
	o.profile = p;
	o.condition = GW_COND_COMBINED;
	o.rate_hz = 8192;
	o.noise_g = noise;
	o.seed = seed;
	assert_int_equal(gw_model_new(&cfg, &o, &m, err), 0);
	assert_int_equal(gw_model_run(m, buf, n / 2), 0);
	assert_int_equal(gw_model_run(m, buf + n / 2 * gw_model_channels(m), n - n / 2), 0);
	gw_model_free(m);
	gw_profile_free(p);
}

/* Same seed, same output (also when run in two blocks); another seed differs; the noise has
 * the requested RMS in g on each accelerometer (0.5 g * 101.3 mV/g on ring_a). */
static void test_determinism_and_noise(void **state)
{
	const size_t n = 8192;
	float *a = malloc(n * 3 * sizeof *a), *b = malloc(n * 3 * sizeof *b);
	float *c = malloc(n * 3 * sizeof *c), *z = malloc(n * 3 * sizeof *z);
	double e = 0;

	(void)state;
	run_noisy(7, 0.5, a, n);
	run_noisy(7, 0.5, b, n);
	run_noisy(8, 0.5, c, n);
	run_noisy(7, 0.0, z, n);
	assert_memory_equal(a, b, n * 3 * sizeof *a);
	assert_memory_not_equal(a, c, n * 3 * sizeof *a);
	for (size_t i = 0; i < n; i++) {
		const double d = a[i * 3] - z[i * 3];

		e += d * d;
		assert_true(a[i * 3 + 2] == z[i * 3 + 2]); /* the tacho has no noise */
	}
	const double rms = sqrt(e / n), want = 0.5 * 0.1013;

	if (fabs(rms - want) > 0.03 * want)
		fail_msg("noise RMS %g V, expected %g V", rms, want);
	free(a);
	free(b);
	free(c);
	free(z);
}

/* gw_model_tvms: with the spall, S-P1 and R-P1 drop to 0 in single contact over the spall;
 * planets 2 and 3 and the reaction stage never go below k_min. With the crack every S-Pn
 * drops and no R-Pn does. */
static void test_tvms_export(void **state)
{
	struct gw_profile *p;
	struct gw_model *m = make("steady:890", GW_COND_COMBINED, 1.0, 51200, &p);
	double k[12];
	int zero_s1 = 0, zero_r1 = 0, low_s[3] = { 0 }, low_r = 0, low_reaction = 0;

	(void)state;
	/* 48 carrier revolutions at 20 points per mesh cycle */
	for (int i = 0; i < 48 * 65 * 20; i++) {
		gw_model_tvms(m, (i + 0.5) / (20 * 65 * FC), k);
		zero_s1 += k[0] == 0;
		zero_r1 += k[3] == 0;
		for (int j = 0; j < 3; j++)
			low_s[j] += k[j] < 2.8e8 - 1;
		low_r += (k[4] < 2.8e8 - 1) + (k[5] < 2.8e8 - 1);
		for (int j = 6; j < 12; j++)
			low_reaction += k[j] < 2.8e8 - 1;
	}
	assert_true(zero_s1 > 0 && zero_r1 > 0);
	assert_true(low_s[1] > 0 && low_s[2] > 0);
	assert_int_equal(low_r, 0);
	assert_int_equal(low_reaction, 0);
	gw_model_free(m);
	gw_profile_free(p);
}

/* A tacho with 5 pulses per carrier revolution: 2 s at 890 rpm is 2 * 2.930 = 5.86 carrier
 * revolutions, 29.3 pulses: 29 rising edges after the one high at t = 0. The sample in which
 * a pulse starts holds the high fraction of its interval, which gives the pulse time to a
 * small fraction of a sample. */
static void test_tacho_on_carrier(void **state)
{
	struct gw_config c = cfg;
	char err[GW_ERR_MAX];
	struct gw_profile *p;
	struct gw_sim_opts o;
	struct gw_model *m;
	const double rate = 8192;
	const size_t n = (size_t)(2 * rate);
	float *buf = malloc(n * 3 * sizeof *buf);
	int edges = 0;
	double worst = 0;

	(void)state;
	c.tacho.shaft = GW_SHAFT_CARRIER;
	c.tacho.pulses_per_rev = 5;
	gw_profile_parse("steady:890", &p, err);
	gw_sim_opts_default(&o);
	o.model = GW_MODEL_TORSIONAL; /* this file tests the torsional model */
	o.profile = p;
	o.rate_hz = rate;
	assert_int_equal(gw_model_new(&c, &o, &m, err), 0);
	assert_int_equal(gw_model_run(m, buf, n), 0);
	for (size_t i = 1; i < n; i++) {
		const double a = buf[(i - 1) * 3 + 2], b = buf[i * 3 + 2];

		if (a < 2.5 && b >= 2.5) {
			/* the edge sample j covers (t_j - 1/rate, t_j] and is high for v / 5 of it */
			const size_t j = a > 0 ? i - 1 : i;
			const double v = buf[j * 3 + 2];
			const double t_edge = (double)j / rate - v / 5.0 / rate;
			const double k = round(t_edge * FC * 5);

			worst = fmax(worst, fabs(t_edge - k / (FC * 5)) * rate);
			edges++;
		}
	}
	assert_int_equal(edges, 29);
	if (worst > 0.01)
		fail_msg("edge time off by %g samples", worst);
	free(buf);
	gw_model_free(m);
	gw_profile_free(p);
}

/* Another gearbox: 60/12/84 with 12 planets (30 DOF, mesh-state keys beyond 64 bits) runs,
 * stays finite and keeps every mode above zero. */
static void test_twelve_planets(void **state)
{
	struct gw_config c = cfg;
	char err[GW_ERR_MAX];
	struct gw_profile *p;
	struct gw_sim_opts o;
	struct gw_model *m;
	double hz[GW_MODEL_MAX_DOF];
	float buf[400 * 3];

	(void)state;
	c.gearbox.zs = 60;
	c.gearbox.zp = 12;
	c.gearbox.zr = 84;
	c.gearbox.n_planets = 12;
	gw_profile_parse("steady:600", &p, err);
	gw_sim_opts_default(&o);
	o.model = GW_MODEL_TORSIONAL; /* this file tests the torsional model */
	o.profile = p;
	o.condition = GW_COND_COMBINED;
	o.rate_hz = 8000;
	if (gw_model_new(&c, &o, &m, err) < 0)
		fail_msg("%s", err);
	assert_int_equal(gw_model_dof(m), 30);
	assert_int_equal(gw_model_modes(m, hz, NULL), 0);
	assert_true(hz[0] > 10);
	assert_int_equal(gw_model_run(m, buf, 400), 0);
	for (int i = 0; i < 400 * 3; i++)
		assert_true(isfinite(buf[i]));
	gw_model_free(m);
	gw_profile_free(p);
}

static void test_rejects(void **state)
{
	char err[GW_ERR_MAX];
	struct gw_sim_opts o;
	struct gw_model *m;
	struct gw_config bad = cfg;

	(void)state;
	gw_sim_opts_default(&o);
	o.model = GW_MODEL_TORSIONAL; /* this file tests the torsional model */
	assert_int_equal(gw_model_new(&cfg, &o, &m, err), -EINVAL); /* no profile */
	assert_null(m);
	assert_true(strlen(err) > 0);
	bad.gearbox.held = GW_MEMBER_CARRIER;
	bad.gearbox.input = GW_MEMBER_SUN;
	struct gw_profile *p;

	gw_profile_parse("steady:100", &p, err);
	o.profile = p;
	assert_int_equal(gw_model_new(&bad, &o, &m, err), -EINVAL);
	assert_non_null(strstr(err, "ring held"));
	/* nothing holds the mechanism mode: singular */
	bad = cfg;
	bad.model.motor_coupling_nm_per_rad = 1e-9;
	assert_int_equal(gw_model_new(&bad, &o, &m, err), -EINVAL);
	gw_profile_free(p);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_static_deflection),
		cmocka_unit_test(test_modes),
		cmocka_unit_test(test_baseline_lines),
		cmocka_unit_test(test_fault_families),
		cmocka_unit_test(test_runup),
		cmocka_unit_test(test_determinism_and_noise),
		cmocka_unit_test(test_tvms_export),
		cmocka_unit_test(test_tacho_on_carrier),
		cmocka_unit_test(test_twelve_planets),
		cmocka_unit_test(test_rejects),
	};

	return cmocka_run_group_tests(tests, setup, NULL);
}
