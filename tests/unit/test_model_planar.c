/* The planar model (model/planar.h): its parameter file, the one-centre-distance geometry by
 * hand, rigid-body motions that strain nothing, modes of a reduced case against their closed
 * form, the fitted modes against the rig's, energy conservation without damping, the
 * acceleration's growth with speed, the one-flank spall's envelope lines, severity (the spall's
 * and the crack's, past the centreline to the cut-through tooth), the mesh line by symmetry, and
 * the time step's convergence. Steady spectra use 5600 samples per carrier revolution (16408 Hz
 * at 890 rpm) so that gw_test_spectrum.h's order spectrum is exact. */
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
#include "gw_test_tmp.h"
#include "model.h"
#include "planar.h"
#include "profile.h"

#define RPM 890.0
#define FC (RPM / 60.0 * 16.0 / 81.0)   /* carrier, 2.930 Hz */
#define PER_REV 5600
#define SKIP_S 0.5

static struct gw_config cfg;
static struct gw_planar_params pp;

static int setup(void **state)
{
	char err[GW_ERR_MAX];

	(void)state;
	if (gw_config_load("etc/gearwatch.conf", &cfg, err) < 0 ||
	    gw_planar_params_for(cfg.path, NULL, &pp, err) < 0) {
		fprintf(stderr, "%s\n", err);
		return -1;
	}
	return 0;
}

static struct gw_model *make_full(const struct gw_config *c, const struct gw_planar_params *par,
				  const char *spec, enum gw_condition cond, double sev,
				  double rate, struct gw_profile **p)
{
	char err[GW_ERR_MAX];
	struct gw_sim_opts o;
	struct gw_model *m;

	assert_int_equal(gw_profile_parse(spec, p, err), 0);
	gw_sim_opts_default(&o);
	o.profile = *p;
	o.condition = cond;
	o.spall_severity = o.crack_severity = sev;
	o.rate_hz = rate;
	o.model = GW_MODEL_PLANAR;
	o.planar = par;
	if (gw_model_new(c, &o, &m, err) < 0)
		fail_msg("%s", err);
	return m;
}

static size_t dof_of(const struct gw_model *m, const char *name)
{
	for (size_t i = 0; i < gw_model_dof(m); i++)
		if (strcmp(gw_model_dof_name(m, i), name) == 0)
			return i;
	fail_msg("no DOF %s", name);
	return 0;
}

/* Channel 0 (the first accelerometer) for n frames after skip frames, m/s^2 -> volts as
 * written; callers compare ratios. */
static double *channel0(struct gw_model *m, size_t skip, size_t n)
{
	const size_t nc = gw_model_channels(m);
	float *buf = malloc((skip + n) * nc * sizeof *buf);
	double *x = malloc(n * sizeof *x);

	assert_non_null(buf);
	assert_non_null(x);
	assert_int_equal(gw_model_run(m, buf, skip + n), 0);
	for (size_t i = 0; i < n; i++)
		x[i] = buf[(skip + i) * nc];
	free(buf);
	return x;
}

static double rms(const double *x, size_t n)
{
	double s = 0, mean = 0;

	for (size_t i = 0; i < n; i++)
		mean += x[i] / (double)n;
	for (size_t i = 0; i < n; i++)
		s += (x[i] - mean) * (x[i] - mean);
	return sqrt(s / (double)n);
}

static void test_params_file(void **state)
{
	struct gw_planar_params def, bad;
	char err[GW_ERR_MAX], dir[4096], path[4096];

	(void)state;
	/* the shipped file holds the built-in values, key for key */
	gw_planar_params_default(&def);
	assert_string_equal(pp.path, "etc/model-planar.conf");
	struct gw_planar_params shipped = pp;

	memset(shipped.path, 0, sizeof shipped.path);
	assert_memory_equal(&def, &shipped, sizeof def);

	assert_int_equal(gw_test_tmpdir(dir, sizeof dir, "planar"), 0);
	gw_test_path(dir, "planar.conf", path, sizeof path);
	FILE *f = fopen(path, "w");

	assert_non_null(f);
	fputs("; comment\n[planar]\nk_sun_bearing_n_per_m = 2e8\nk_ring_test_n_per_m = 1e3\n", f);
	fclose(f);
	gw_planar_params_default(&bad);
	assert_int_equal(gw_planar_params_load(path, &bad, err), -EINVAL);
	assert_non_null(strstr(err, "planar.conf:4: k_ring_test_n_per_m: expected a number in"));
	assert_true(bad.k_sun_bearing == 2e8);
	f = fopen(path, "w");
	fputs("[planar]\nsensor_axis = radial\npath_asymmetry = 0.1, -0.1\nbogus = 1\n", f);
	fclose(f);
	assert_int_equal(gw_planar_params_load(path, &bad, err), -EINVAL);
	assert_non_null(strstr(err, "planar.conf:4: unknown key 'bogus'"));
	assert_int_equal(bad.sensor_axis_radial, 1);
	assert_true(bad.path_asymmetry[0] == 0.1 && bad.path_asymmetry[1] == -0.1 &&
		    bad.path_asymmetry[2] == 0);
	remove(path);
}

/* One centre distance for both meshes: a = (84.0 + 86.1) / 2 = 85.05 mm; base radii
 * 2.1 cos 25 deg x 16 / 24 / 65 = 30.4519 / 45.6779 / 123.7110 mm; cos alpha_s =
 * 76.1299 / 85.05 (26.4763 deg), cos alpha_r = 78.0331 / 85.05 (23.4372 deg). */
static void test_geometry(void **state)
{
	struct gw_planar_geometry g;
	char err[GW_ERR_MAX];

	(void)state;
	assert_int_equal(gw_planar_geometry(&cfg.gearbox, 0, &g, err), 0);
	assert_true(fabs(g.a_m - 85.05e-3) < 1e-9);
	assert_true(fabs(g.rb_s - 30.4519e-3) < 1e-7 && fabs(g.rb_r - 123.7110e-3) < 1e-7);
	assert_true(fabs(g.alpha_s * 180 / M_PI - 26.4763) < 1e-4);
	assert_true(fabs(g.alpha_r * 180 / M_PI - 23.4372) < 1e-4);
	/* inv a' = inv a + 2 tan a (x1 + x2) / (z1 + z2) gives the shifts back */
	struct gw_gearbox shifted = cfg.gearbox;
	struct gw_contact c;

	shifted.shift_sun = g.shift_sun;
	shifted.shift_planet = 0;
	shifted.shift_ring = g.shift_ring;
	assert_int_equal(gw_kin_contact_ratios(&shifted, &c), 0);
	assert_true(fabs(c.centre_sp_mm - 85.05) < 1e-6 && fabs(c.centre_rp_mm - 85.05) < 1e-6);
	assert_true(fabs(c.sun_planet - g.eps_sp) < 1e-9 && fabs(c.ring_planet - g.eps_rp) < 1e-9);
	assert_true(g.eps_sp > 1.2 && g.eps_sp < 1.5 && g.eps_rp > 1.5 && g.eps_rp < 1.9);
	/* the pitch point inside each contact; the ring mesh half a tooth off for even Zp
	 * (Parker & Lin 2004), give or take the tooth-thickness and engagement offsets */
	assert_true(g.pitch_sp > 0 && g.pitch_sp < g.eps_sp && g.pitch_rp > 0 && g.pitch_rp < g.eps_rp);
	assert_true(g.ring_sun_phase >= 0 && g.ring_sun_phase < 1);
	/* a centre distance the base circles cannot reach */
	assert_int_equal(gw_planar_geometry(&cfg.gearbox, 70, &g, err), -EINVAL);
	assert_non_null(strstr(err, "centre distance 70.000 mm"));
}

/* A rigid rotation of a stage (u = r theta of every body, planet centres moving tangentially
 * with the carrier) and a rigid translation strain no mesh: the operating pressure angles. */
static void test_rigid_body(void **state)
{
	struct gw_profile *p;
	struct gw_model *m = make_full(&cfg, &pp, "steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	const struct gw_planar_geometry *g = gw_planar_geom(gw_model_planar(m));
	double q[GW_MODEL_MAX_DOF] = { 0 }, ds[3], dr[3];
	const double th = 1e-3, x = 1e-5;

	(void)state;
	q[dof_of(m, "test.carrier.u")] = g->a_m * th;
	q[dof_of(m, "test.ring.u")] = g->rb_r * th;
	q[dof_of(m, "test.sun.u")] = g->rb_s * th;
	for (int n = 0; n < 3; n++) {
		char name[32];

		snprintf(name, sizeof name, "test.planet%d.eta", n + 1);
		q[dof_of(m, name)] = g->a_m * th;
		snprintf(name, sizeof name, "test.planet%d.u", n + 1);
		q[dof_of(m, name)] = g->rb_p * th;
	}
	gw_model_mesh_deflections(m, q, 0, ds, dr);
	for (int n = 0; n < 3; n++)
		assert_true(fabs(ds[n]) < 1e-18 && fabs(dr[n]) < 1e-18);
	memset(q, 0, sizeof q);
	for (const char *const *b = (const char *const[]){ "carrier", "ring", "sun", NULL }; *b; b++) {
		char name[32];

		snprintf(name, sizeof name, "reaction.%s.x", *b);
		q[dof_of(m, name)] = x;
	}
	for (int n = 0; n < 3; n++) {
		char name[32];
		const double psi = 2 * M_PI * n / 3;

		snprintf(name, sizeof name, "reaction.planet%d.zeta", n + 1);
		q[dof_of(m, name)] = x * cos(psi);
		snprintf(name, sizeof name, "reaction.planet%d.eta", n + 1);
		q[dof_of(m, name)] = -x * sin(psi);
	}
	gw_model_mesh_deflections(m, q, 1, ds, dr);
	for (int n = 0; n < 3; n++)
		assert_true(fabs(ds[n]) < 1e-20 && fabs(dr[n]) < 1e-20);
	/* the static load: 600 N m through the three ring meshes, F = T / (N rb_r) each at the
	 * mean stiffness, F / k_mean; the torque balance of each planet gives the sun meshes the
	 * same force */
	gw_model_static(m, q);
	gw_model_mesh_deflections(m, q, 0, ds, dr);
	const double f = 600.0 / (3 * g->rb_r);
	const double k_r = gw_tvms_mean(gw_planar_tvms(gw_model_planar(m)), 1);

	for (int n = 0; n < 3; n++)
		assert_true(fabs(dr[n] * k_r - f) < 1e-6 * f);
	gw_model_free(m);
	gw_profile_free(p);
}

static bool has_pair(const double *hz, size_t n, double f)
{
	int found = 0;

	for (size_t i = 0; i < n; i++)
		found += fabs(hz[i] - f) < 1e-6 * f;
	return found >= 2;
}

/* Meshes released (1 N/m): every body on its own supports. Test ring with the arm's mass on
 * k_ring_test, the sun on its bearing: sqrt(k / m) / 2 pi, twice (x and y). The carrier with
 * the three planets on their bearings, both stages in phase (hub unstrained) and in
 * opposition (hub twice), from the 2 x 2 problem
 *   [m_c 0; 0 N m_p] w^2 = [k_c + N k_p (+ 2 k_h), -N k_p; -N k_p, N k_p]. */
static void test_modes_closed_form(void **state)
{
	struct gw_config c = cfg;
	struct gw_profile *p;

	(void)state;
	c.model.k_sp_min_n_per_m = c.model.k_sp_max_n_per_m = 1;
	c.model.k_rp_min_n_per_m = c.model.k_rp_max_n_per_m = 1;
	struct gw_model *m = make_full(&c, &pp, "steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	double hz[GW_MODEL_MAX_DOF];
	const size_t n = gw_model_dof(m);

	assert_int_equal(n, 36);
	assert_int_equal(gw_model_modes(m, hz, NULL), 0);
	for (size_t i = 1; i < n; i++)
		assert_true(hz[i] >= hz[i - 1]);
	assert_true(has_pair(hz, n, sqrt(pp.k_ring_test / (pp.ring_mass_kg + pp.arm_mass_kg)) / (2 * M_PI)));
	assert_true(has_pair(hz, n, sqrt(pp.k_ring_reaction / pp.ring_mass_kg) / (2 * M_PI)));
	assert_true(has_pair(hz, n, sqrt(pp.k_sun_bearing / pp.sun_mass_kg) / (2 * M_PI)));
	for (int hub = 0; hub < 2; hub++) {
		const double mc = pp.carrier_mass_kg, mp = 3 * cfg.model.planet_mass_kg;
		const double kp = 3 * pp.k_planet_bearing, k11 = pp.k_carrier_bearing + kp +
			2 * hub * pp.k_hub_radial;
		/* det([k11 - mc w2, -kp; -kp, kp - mp w2]) = 0 */
		const double a = mc * mp, b = -(k11 * mp + kp * mc), cc = k11 * kp - kp * kp;
		const double disc = sqrt(b * b - 4 * a * cc);

		assert_true(has_pair(hz, n, sqrt((-b - disc) / (2 * a)) / (2 * M_PI)));
		assert_true(has_pair(hz, n, sqrt((-b + disc) / (2 * a)) / (2 * M_PI)));
	}
	gw_model_free(m);
	gw_profile_free(p);
}

/* The identified model: every measured frequency of seed Table 3 within 3 % of a mode. */
static void test_modes_fitted(void **state)
{
	struct gw_profile *p;
	struct gw_model *m = make_full(&cfg, &pp, "steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	double hz[GW_MODEL_MAX_DOF];
	const double meas[5] = { 352, 364, 386, 406, 413 };

	(void)state;
	assert_int_equal(gw_model_modes(m, hz, NULL), 0);
	for (int i = 0; i < 5; i++) {
		double best = INFINITY;

		for (size_t j = 0; j < gw_model_dof(m); j++)
			best = fmin(best, fabs(hz[j] - meas[i]) / meas[i]);
		assert_true(best < 0.03);
	}
	/* no mode near zero: the coupling holds the loop, the supports every translation */
	assert_true(hz[0] > 50);
	gw_model_free(m);
	gw_profile_free(p);
}

/* No damping, frozen mesh stiffness (steady:0): from a displaced, moving start the total
 * energy 1/2 v'Mv + 1/2 q'Kq - f'q stays constant (average acceleration conserves it). */
static void test_energy_balance(void **state)
{
	struct gw_planar_params und = pp;
	struct gw_profile *p;

	(void)state;
	und.rayleigh_alpha_per_s = und.rayleigh_beta_s = 0;
	struct gw_model *m = make_full(&cfg, &und, "steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	struct gw_planar *pl = gw_model_planar(m);
	double q[GW_MODEL_MAX_DOF], v[GW_MODEL_MAX_DOF] = { 0 };
	float buf[4096 * 8];

	gw_model_state(m, q, NULL, NULL);
	const double e_static = gw_planar_energy(pl);

	q[dof_of(m, "test.ring.x")] += 1e-5;
	q[dof_of(m, "test.sun.u")] += 2e-6;
	v[dof_of(m, "reaction.planet2.zeta")] = 1e-3;
	gw_planar_set_state(pl, q, v);
	const double e0 = gw_planar_energy(pl);

	assert_true(e0 - e_static > 1e-4);
	assert_true(gw_model_channels(m) <= 8);
	for (int i = 0; i < 10; i++) {
		assert_int_equal(gw_model_run(m, buf, 4096), 0);
		if (!(fabs(gw_planar_energy(pl) - e0) < 1e-9 * (e0 - e_static)))
			print_message("energy %.12g start %.12g static %.12g\n", gw_planar_energy(pl), e0, e_static);
		assert_true(fabs(gw_planar_energy(pl) - e0) < 1e-9 * (e0 - e_static));
	}
	gw_model_free(m);
	gw_profile_free(p);
	/* with damping the same start loses energy */
	m = make_full(&cfg, &pp, "steady:0", GW_COND_HEALTHY, 0, 51200, &p);
	pl = gw_model_planar(m);
	gw_planar_set_state(pl, q, v);
	double last = gw_planar_energy(pl);

	for (int i = 0; i < 5; i++) {
		assert_int_equal(gw_model_run(m, buf, 4096), 0);
		assert_true(gw_planar_energy(pl) < last);
		last = gw_planar_energy(pl);
	}
	gw_model_free(m);
	gw_profile_free(p);
}

static double rms_at(double rpm, double seconds)
{
	char spec[32];
	struct gw_profile *p;

	snprintf(spec, sizeof spec, "steady:%g", rpm);
	struct gw_model *m = make_full(&cfg, &pp, spec, GW_COND_HEALTHY, 0, 51200, &p);
	const size_t n = (size_t)(seconds * 51200);
	double *x = channel0(m, (size_t)(SKIP_S * 51200), n);
	const double r = rms(x, n);

	free(x);
	gw_model_free(m);
	gw_profile_free(p);
	return r;
}

/* An acceleration: quasi-static force changes give none, so the level grows with speed,
 * about as speed^2 below the first resonance ((890/300)^2 = +18.9 dB) and faster where a
 * speed brings a strong low mesh harmonic onto a mode: at 890 rpm the 10th (1907 Hz, beside
 * the 1941 Hz pair) carries 52 % of the power and the 2nd (378 Hz, beside the 386 Hz pair)
 * 33 %; at 300 rpm only weak high harmonics reach a mode under the smooth engagement.
 * Measured +29.3 dB with the shipped 2 % damping in the band (+31.3 with 1 %): the +20.2 dB
 * measured before the planet-pass window was computed at every step came from the held
 * window's jumps, which made most of the 300 rpm level (docs/theory.md §4b). Bounds: speed^2
 * less 1 dB .. the issue's +30 dB, and 60 rpm at least 30 dB below 890. Whole carrier
 * revolutions. */
static void test_speed_squared(void **state)
{
	(void)state;
	const double r890 = rms_at(890, 4 * 60.0 / 890 * 81 / 16);
	const double r300 = rms_at(300, 2 * 60.0 / 300 * 81 / 16);
	const double r60 = rms_at(60, 1 * 60.0 / 60 * 81 / 16);
	const double d300 = 20 * log10(r890 / r300), d60 = 20 * log10(r890 / r60);

	print_message("planar RMS: 890 rpm %.4g, 300 %.4g (%.1f dB), 60 %.4g (%.1f dB)\n", r890,
		      r300, d300, r60, d60);
	assert_true(d300 > 18 && d300 < 30);
	assert_true(d60 > 30);
}

/* x replaced by the envelope (magnitude of the analytic signal) of its band [lo, hi] Hz. */
static void envelope(double *x, size_t n, double rate, double lo, double hi)
{
	fftw_complex *X = fftw_alloc_complex(n), *y = fftw_alloc_complex(n);

	for (size_t i = 0; i < n; i++)
		y[i] = x[i];
	fftw_plan f = fftw_plan_dft_1d((int)n, y, X, FFTW_FORWARD, FFTW_ESTIMATE);

	fftw_execute(f);
	fftw_destroy_plan(f);
	for (size_t k = 0; k < n; k++) {
		const double fk = (double)k * rate / (double)n;

		/* one-sided: the analytic signal of the band */
		X[k] = (k <= n / 2 && fk >= lo && fk <= hi) ? 2.0 * X[k] : 0.0;
	}
	fftw_plan b = fftw_plan_dft_1d((int)n, X, y, FFTW_BACKWARD, FFTW_ESTIMATE);

	fftw_execute(b);
	fftw_destroy_plan(b);
	for (size_t i = 0; i < n; i++)
		x[i] = cabs(y[i]) / (double)n;
	fftw_free(X);
	fftw_free(y);
}

/* x minus its carrier-synchronous average over the revs whole revolutions (PER_REV samples
 * each): the residual of the time-synchronous average. The healthy rig's signal (integer
 * carrier orders) goes; a planet's lines (k Zr/Zp + j) stay, but for k a multiple of Zp. */
static void tsa_residual(double *x, size_t revs)
{
	double *avg = calloc(PER_REV, sizeof *avg);

	assert_non_null(avg);
	for (size_t r = 0; r < revs; r++)
		for (size_t i = 0; i < PER_REV; i++)
			avg[i] += x[r * PER_REV + i] / (double)revs;
	for (size_t r = 0; r < revs; r++)
		for (size_t i = 0; i < PER_REV; i++)
			x[r * PER_REV + i] -= avg[i];
	free(avg);
}

/* Envelope order spectrum (band 1.5-5 kHz: the modes above the mesh harmonics that a spall's
 * edges ring) over 24 carrier revolutions: line[k - 1] at k f_m / Zp, k = 1..4, of the envelope
 * of the TSA residual; raw[0..1] (optional) the lines k = 1, 2 of the raw signal's envelope. */
static void envelope_lines(enum gw_condition c, double sev, enum gw_spall_flank flank,
			   double *line, double *raw, double *comb)
{
	char err[GW_ERR_MAX];
	struct gw_profile *p;
	struct gw_sim_opts o;
	struct gw_model *m;
	const double rate = PER_REV * FC, revs = 24;

	assert_int_equal(gw_profile_parse("steady:890", &p, err), 0);
	gw_sim_opts_default(&o);
	o.profile = p;
	o.condition = c;
	o.spall_severity = sev;
	o.rate_hz = rate;
	o.model = GW_MODEL_PLANAR;
	o.planar = &pp;
	o.spall_flank = flank;
	if (gw_model_new(&cfg, &o, &m, err) < 0)
		fail_msg("%s", err);
	const size_t n = (size_t)(revs * PER_REV);
	double *x = channel0(m, (size_t)(SKIP_S * rate), n);
	struct gw_order_spectrum s = { 0 };

	if (comb) {
		double mx;

		assert_int_equal(gw_order_spectrum_compute(x, n, revs, &s), 0);
		gw_test_comb_level(&s, GW_TEST_COMB_PLANET, 40, 210, 1.0, &mx, comb);
		gw_order_spectrum_free(&s);
	}
	if (raw) {
		double *y = malloc(n * sizeof *y);

		assert_non_null(y);
		memcpy(y, x, n * sizeof *y);
		envelope(y, n, rate, 1500, 5000);
		assert_int_equal(gw_order_spectrum_compute(y, n, revs, &s), 0);
		raw[0] = gw_order_amp(&s, 65.0 / 24);
		raw[1] = gw_order_amp(&s, 2 * 65.0 / 24);
		gw_order_spectrum_free(&s);
		free(y);
	}
	tsa_residual(x, (size_t)revs);
	envelope(x, n, rate, 1500, 5000);

	assert_int_equal(gw_order_spectrum_compute(x, n, revs, &s), 0);
	for (int k = 1; k <= 4; k++)
		line[k - 1] = gw_order_amp(&s, k * 65.0 / 24);
	gw_order_spectrum_free(&s);
	free(x);
	gw_model_free(m);
	gw_profile_free(p);
}

/* One flank (the ring side, the default, or the sun side): one contact of the spalled flank per
 * planet revolution relative to the carrier, T = Zp / f_m, a train of bursts whose envelope
 * lines are (2 / T) |E(k / T)|, E the spectrum of one burst's envelope: for a burst decaying as
 * exp(-t / tau), line 1 / line 2 = sqrt((1 + 4 x^2) / (1 + x^2)), x = 2 pi tau / T, at least 1
 * and near 1 for bursts short against T (docs/theory.md §4). The planet-pass window scales
 * every k alike (its harmonics move lines by whole carrier orders). Both flanks: a second burst
 * about T / 2 later, f_m / Zp cancels down to the flanks' difference, 2 f_m / Zp adds.
 * Measured on the TSA residual: the raw signal's band holds the healthy mesh harmonics 23 dB
 * above the bursts, and its envelope then shows the bursts' part in phase with them, a
 * spectrum near the band's carriers rather than the bursts' envelope (-1.0 dB here). */
static void test_spall_one_flank(void **state)
{
	double h[4], r[4], sf[4], b[4], raw[2];

	(void)state;
	envelope_lines(GW_COND_HEALTHY, 0, GW_FLANK_DEFAULT, h, NULL, NULL);
	envelope_lines(GW_COND_SPALL, 1, GW_FLANK_DEFAULT, r, raw, NULL);
	envelope_lines(GW_COND_SPALL, 1, GW_FLANK_SUN, sf, NULL, NULL);
	envelope_lines(GW_COND_SPALL, 1, GW_FLANK_BOTH, b, NULL, NULL);
	const double ring_db = 20 * log10(r[0] / r[1]), sun_db = 20 * log10(sf[0] / sf[1]);
	const double both_db = 20 * log10(b[0] / b[1]), raw_db = 20 * log10(raw[0] / raw[1]);
	/* tau from the ring flank's line 1 / line 2, and what it predicts for line 4 */
	const double q = pow(r[0] / r[1], 2), x2 = (q - 1) / (4 - q);
	const double pred4 = r[0] * sqrt((1 + x2) / (1 + 16 * x2));

	print_message("envelope (TSA residual) f_m/Zp re 2 f_m/Zp: ring flank %+.2f dB, sun flank "
		      "%+.2f dB, both %+.2f dB; raw envelope, ring flank %+.2f dB; healthy line %.2g, "
		      "ring flank %.2g; burst tau %.2f ms, line 4 %.4g (predicted %.4g)\n", ring_db,
		      sun_db, both_db, raw_db, h[0], r[0], sqrt(x2) / (2 * M_PI) * 24 / (65 * FC) * 1e3,
		      r[3], pred4);
	print_message("  lines k = 1..4: ring %.3g %.3g %.3g %.3g, sun %.3g %.3g %.3g %.3g, both %.3g "
		      "%.3g %.3g %.3g\n", r[0], r[1], r[2], r[3], sf[0], sf[1], sf[2], sf[3], b[0], b[1],
		      b[2], b[3]);
	assert_true(r[0] > 100 * h[0] && sf[0] > 100 * h[0]);
	/* one flank: f_m / Zp at least as strong as 2 f_m / Zp, within 3 dB (short bursts), the
	 * lines falling with k as one burst's envelope spectrum does */
	assert_true(ring_db >= 0 && ring_db < 3 && sun_db >= 0 && sun_db < 3);
	assert_true(r[1] > r[2] && r[2] > r[3] && sf[1] > sf[2] && sf[2] > sf[3]);
	assert_true(fabs(r[3] / pred4 - 1) < 0.05);
	/* both flanks: f_m / Zp far weaker relative to 2 f_m / Zp */
	assert_true(both_db < -10);
	assert_true(ring_db - both_db > 10 && sun_db - both_db > 10);
}

/* Severity scales the spall's size: the planet fault comb around the first three mesh
 * harmonics (its family-only lines, 40-210 carrier orders) rises with every step 0.05 -> 2. */
static void test_severity_monotonic(void **state)
{
	const double sev[] = { 0.05, 0.25, 0.5, 1, 2 };
	double last = -400;

	(void)state;
	for (size_t i = 0; i < sizeof sev / sizeof sev[0]; i++) {
		double line[4], comb;

		envelope_lines(GW_COND_SPALL, sev[i], GW_FLANK_DEFAULT, line, NULL, &comb);
		print_message("severity %.2f: planet comb %.1f dB, envelope f_m/Zp %.4g\n", sev[i],
			      comb, line[0]);
		assert_true(comb > last);
		last = comb;
	}
	/* the TVMS: a quarter of the face lost at 0.25, over a quarter of the extent */
	struct gw_profile *p, *p1;
	struct gw_model *m = make_full(&cfg, &pp, "steady:0", GW_COND_SPALL, 0.25, 51200, &p);
	const struct gw_tvms *t = gw_planar_tvms(gw_model_planar(m));
	struct gw_model *m1 = make_full(&cfg, &pp, "steady:0", GW_COND_SPALL, 1, 51200, &p1);
	const struct gw_tvms *t1 = gw_planar_tvms(gw_model_planar(m1));

	assert_true(fabs(t->spall_loss - 0.25) < 1e-12 && t1->spall_loss == 1.0);
	assert_true(t1->ring_spall_end - t1->ring_spall_start >
		    3.5 * (t->ring_spall_end - t->ring_spall_start));
	assert_true(t1->spall_meshes == 2u);
	gw_model_free(m);
	gw_model_free(m1);
	gw_profile_free(p);
	gw_profile_free(p1);
}

/* The sun fault comb's family-only lines (40-210 carrier orders, 16 revolutions: the sun
 * family complete) of a crack of this severity, amplitudes in amp[] (NCOMB_SUN). */
#define NCOMB_SUN 400
static size_t crack_comb(double sev, double *amp, double *loss)
{
	struct gw_profile *p;
	const double rate = PER_REV * FC, revs = 16;
	struct gw_model *m = make_full(&cfg, &pp, "steady:890", GW_COND_CRACK, sev, rate, &p);
	const size_t n = (size_t)(revs * PER_REV);
	double *x = channel0(m, (size_t)(SKIP_S * rate), n);
	struct gw_order_spectrum s = { 0 };
	size_t nl = 0;

	*loss = gw_planar_tvms(gw_model_planar(m))->crack_loss;
	assert_int_equal(gw_order_spectrum_compute(x, n, revs, &s), 0);
	for (long k = 40 * 48; k <= 210 * 48 && nl < NCOMB_SUN; k++)
		if (gw_test_comb_of48(k) == GW_TEST_COMB_SUN && (k * 16) % 48 == 0)
			amp[nl++] = gw_order_amp(&s, k / 48.0);
	gw_order_spectrum_free(&s);
	free(x);
	gw_model_free(m);
	gw_profile_free(p);
	return nl;
}

/* The crack grows with severity past 1 (5 mm) along its straight path at 70 degrees: past the
 * centreline (4.62 mm, severity 0.92, on this sun's 4.34 mm root half-thickness at the one
 * centre distance) the ligament shrinks until the crack reaches the opposite flank at the root,
 * 2 x 4.34 / sin 70 = 9.25 mm (severity 1.85): the tooth cut through, its pair's stiffness lost
 * (loss 1), deeper cracks the same. The excitation is linear in the loss (the parametric term
 * acts on the static deflection), so every line of the sun comb rises with it: strictly up to
 * 1.85, then stays. */
static void test_crack_severity_monotonic(void **state)
{
	const double sev[] = { 0.05, 0.25, 0.5, 1, 1.5, 1.75, 2 };
	static double amp[sizeof sev / sizeof sev[0]][NCOMB_SUN];
	double loss[sizeof sev / sizeof sev[0]];
	size_t nl = 0;
	const size_t ns = sizeof sev / sizeof sev[0];

	(void)state;
	for (size_t i = 0; i < ns; i++) {
		double mx = 0;

		nl = crack_comb(sev[i], amp[i], &loss[i]);
		for (size_t l = 0; l < nl; l++)
			mx = fmax(mx, amp[i][l]);
		print_message("crack severity %.2f: loss %.4f, strongest sun comb line %.4g\n", sev[i],
			      loss[i], mx);
		if (i == 0)
			continue;
		assert_true(loss[i] > loss[i - 1]);
		size_t checked = 0;
		double lo = INFINITY, hi = 0;

		for (size_t l = 0; l < nl; l++) {
			if (amp[i - 1][l] < 1e-4 * mx)
				continue;
			checked++;
			/* the rise of each line follows the loss's */
			const double rise = amp[i][l] / amp[i - 1][l], want = loss[i] / loss[i - 1];

			lo = fmin(lo, rise / want);
			hi = fmax(hi, rise / want);
			assert_true(rise > 1.0);
		}
		print_message("  %zu lines, rise re the loss's %.4f..%.4f\n", checked, lo, hi);
		assert_true(checked >= 10 && lo > 0.9 && hi < 1.1);
	}
	/* the TVMS: past the centreline, through at 9.25 mm, saturated beyond */
	char err[GW_ERR_MAX];
	struct gw_planar_geometry g;

	assert_int_equal(gw_planar_geometry(&cfg.gearbox, pp.centre_distance_mm, &g, err), 0);
	struct gw_config c2 = cfg;

	c2.gearbox.shift_sun = g.shift_sun;
	c2.gearbox.shift_planet = 0;
	c2.gearbox.shift_ring = g.shift_ring;
	const double through = gw_tvms_crack_through_mm(&c2);

	assert_true(fabs(through - 9.245) < 0.005);
	assert_true(gw_tvms_crack_loss(&c2, through - 0.05, true) < 1.0);
	assert_true(gw_tvms_crack_loss(&c2, through, true) == 1.0);
	assert_true(loss[ns - 1] == 1.0 && loss[ns - 2] > 0.96 && loss[ns - 2] < 1.0);
	/* held at the centreline (the torsional model's crack), it would stop at severity 0.92 */
	assert_true(gw_tvms_crack_loss(&c2, 10.0, false) == gw_tvms_crack_loss(&c2, 4.7, false));
	assert_true(gw_tvms_crack_loss(&c2, 5.0, true) > gw_tvms_crack_loss(&c2, 5.0, false) + 0.04);
}

/* Healthy order spectrum of channel 0 over 24 carrier revolutions with these parameters; the
 * amplitude at every integer carrier order 0..NORD and the strongest line. */
#define NORD 400
static void healthy_orders(const struct gw_planar_params *par, double *amp, double *mx)
{
	struct gw_profile *p;
	const double rate = PER_REV * FC, revs = 24;
	struct gw_model *m = make_full(&cfg, par, "steady:890", GW_COND_HEALTHY, 0, rate, &p);
	const size_t n = (size_t)(revs * PER_REV);
	double *x = channel0(m, (size_t)(SKIP_S * rate), n);
	struct gw_order_spectrum s = { 0 };

	assert_int_equal(gw_order_spectrum_compute(x, n, revs, &s), 0);
	*mx = 0;
	for (size_t k = 1; k < s.n_bins; k++)
		*mx = fmax(*mx, s.amp[k]);
	for (int o = 0; o <= NORD; o++)
		amp[o] = gw_order_amp(&s, o);
	gw_order_spectrum_free(&s);
	free(x);
	gw_model_free(m);
	gw_profile_free(p);
}

/* The mesh line at a ring sensor (docs/theory.md §4): with N equally spaced identical planets
 * the rig repeats itself after 1/N carrier revolution (planet n + 1 where n was, every mesh
 * Zr/N and Zs/N cycles on, (Zs + Zr)/N = 27 whole sun teeth), so a fixed sensor sees only
 * carrier orders that are multiples of N, whatever the path: the mesh order 65 is not one.
 * Its fundamental reaches the sensor at 66 (the ring's translation, turning with the carrier)
 * and 63 (the window); 195 = 3 x 65 is a mesh harmonic at its own order (the net torque).
 * Only what breaks the symmetry raises 65: the path asymmetries, a planet pin error, in
 * proportion to it. */
static void test_mesh_line(void **state)
{
	static double amp[NORD + 1];
	struct gw_planar_params par = pp;
	double mx, worst = 0;
	int worst_o = 0;

	(void)state;
	for (int j = 0; j < GW_PLANAR_MAX_PLANETS; j++)
		par.path_asymmetry[j] = 0;
	par.planet1_pin_error_um = 0;
	healthy_orders(&par, amp, &mx);
	/* the analysed band (1.2 kHz at 890 rpm); above it the step's aliases of mesh harmonics
	 * beyond its Nyquist frequency show (order 1049 = 5600 - 4551 at -64 dB) */
	for (int o = 1; o <= 400; o++)
		if (o % 3 && amp[o] > worst) {
			worst = amp[o];
			worst_o = o;
		}
	const double db65 = 20 * log10(amp[65] / mx), db66 = 20 * log10(amp[66] / mx);

	print_message("symmetric rig: order 65 %.1f dB re the strongest, 63 %.1f, 66 %.1f, 129 %.1f, "
		      "195 %.1f; strongest order not a multiple of 3: %d at %.1f dB\n", db65,
		      20 * log10(amp[63] / mx), db66, 20 * log10(amp[129] / mx),
		      20 * log10(amp[195] / mx), worst_o, 20 * log10(worst / mx));
	assert_true(20 * log10(worst / mx) < -110);
	assert_true(db65 < -150);
	assert_true(db66 > -50 && amp[129] > 0.5 * mx && 20 * log10(amp[195] / mx) > -60 &&
		    20 * log10(amp[63] / mx) > -90);

	/* the shipped path asymmetries (+3, -2, 0 %) */
	healthy_orders(&pp, amp, &mx);
	const double db65a = 20 * log10(amp[65] / mx);

	/* a pin error on planet 1, 10 and 30 um (no path asymmetry): the line grows as the error */
	double db65e[2];

	for (int i = 0; i < 2; i++) {
		par.planet1_pin_error_um = i ? 30 : 10;
		healthy_orders(&par, amp, &mx);
		db65e[i] = 20 * log10(amp[65] / mx);
		assert_true(amp[65] < 0.1 * amp[66]);
	}
	/* the same 10 um through the per-planet list; then on every pin: a rotation of the carrier,
	 * no symmetry broken */
	const double a65 = amp[65];

	par.planet1_pin_error_um = 0;
	par.pin_error_um[0] = 30;
	healthy_orders(&par, amp, &mx);
	assert_true(fabs(amp[65] / a65 - 1) < 1e-6);
	par.pin_error_um[1] = par.pin_error_um[2] = 30;
	healthy_orders(&par, amp, &mx);
	const double db65u = 20 * log10(amp[65] / mx);

	print_message("order 65: path asymmetries %.1f dB; pin error 10 um %.1f dB, 30 um %.1f dB, "
		      "30 um on every pin %.1f dB (re the strongest line)\n", db65a, db65e[0],
		      db65e[1], db65u);
	assert_true(db65a > -115 && db65a < -95);
	assert_true(fabs(db65e[1] - db65e[0] - 20 * log10(3.0)) < 0.5);
	assert_true(db65u < -140);
}

/* x low-passed at fc (FFT, bins above zeroed): the band of the kept modes. */
static void low_pass(double *x, size_t n, double rate, double fc)
{
	fftw_complex *X = fftw_alloc_complex(n / 2 + 1);
	fftw_plan f = fftw_plan_dft_r2c_1d((int)n, x, X, FFTW_ESTIMATE);

	fftw_execute(f);
	fftw_destroy_plan(f);
	for (size_t k = 0; k <= n / 2; k++)
		if ((double)k * rate / (double)n > fc)
			X[k] = 0;
	fftw_plan b = fftw_plan_dft_c2r_1d((int)n, X, x, FFTW_ESTIMATE);

	fftw_execute(b);
	fftw_destroy_plan(b);
	fftw_free(X);
	for (size_t i = 0; i < n; i++)
		x[i] /= (double)n;
}

/* The step chosen from the highest kept mode against halved and quartered steps (more steps
 * per period): the same output at 51.2 kHz in the kept modes' band (below 1 kHz) within a
 * few percent, the error falling with the step. */
static void test_step_convergence(void **state)
{
	const double rate = 102400, steps[3] = { 0, 2, 4 }; /* the default, x2, x4 */
	double *x[3];
	const size_t skip = (size_t)(SKIP_S * rate), n = (size_t)rate;
	int ratio[3];

	(void)state;
	for (int i = 0; i < 3; i++) {
		struct gw_planar_params q = pp;
		struct gw_profile *p;

		if (steps[i] > 0)
			q.steps_per_mode_period = pp.steps_per_mode_period * steps[i];
		struct gw_model *m = make_full(&cfg, &q, "steady:890", GW_COND_HEALTHY, 0, rate, &p);

		ratio[i] = gw_planar_ratio(gw_model_planar(m));
		x[i] = channel0(m, skip, n);
		gw_model_free(m);
		gw_profile_free(p);
	}
	assert_true(ratio[0] > ratio[1] && ratio[1] > ratio[2]);
	for (int i = 0; i < 3; i++)
		low_pass(x[i], n, rate, 1000);
	double d[2] = { 0, 0 };
	const double ref = rms(x[2], n);

	for (int i = 0; i < 2; i++) {
		double s = 0;

		for (size_t k = 0; k < n; k++)
			s += (x[i][k] - x[2][k]) * (x[i][k] - x[2][k]);
		d[i] = sqrt(s / (double)n) / ref;
	}
	print_message("step convergence: outputs per step %d %d %d, rel. rms difference %.4f %.4f\n",
		      ratio[0], ratio[1], ratio[2], d[0], d[1]);
	assert_true(d[0] < 0.15);
	assert_true(d[1] < d[0] / 2);
	for (int i = 0; i < 3; i++)
		free(x[i]);
}

/* An output rate below the step's: the same integration (3200 Hz x 4 = 51200 Hz / 4 = 12.8
 * kHz steps), decimated instead of interpolated: below 1 kHz the two outputs agree. */
static void test_low_rate(void **state)
{
	struct gw_profile *p;
	const double t = 1.0;

	(void)state;
	struct gw_model *hi = make_full(&cfg, &pp, "steady:890", GW_COND_HEALTHY, 0, 51200, &p);
	double *x = channel0(hi, (size_t)(SKIP_S * 51200), (size_t)(t * 51200));

	gw_model_free(hi);
	gw_profile_free(p);
	struct gw_model *lo = make_full(&cfg, &pp, "steady:890", GW_COND_HEALTHY, 0, 3200, &p);
	double *y = channel0(lo, (size_t)(SKIP_S * 3200), (size_t)(t * 3200));

	assert_true(fabs(gw_model_step_s(lo) - 4 / 51200.0) < 1e-12);
	gw_model_free(lo);
	gw_profile_free(p);
	low_pass(x, (size_t)(t * 51200), 51200, 1000);
	low_pass(y, (size_t)(t * 3200), 3200, 1000);
	double s = 0, ref = 0;

	for (size_t i = 0; i < (size_t)(t * 3200); i++) {
		s += (x[16 * i] - y[i]) * (x[16 * i] - y[i]);
		ref += y[i] * y[i];
	}
	print_message("3200 Hz against 51200 Hz output below 1 kHz: rel. rms difference %.4f\n",
		      sqrt(s / ref));
	assert_true(sqrt(s / ref) < 0.02);
	free(x);
	free(y);
}

static void test_rejects(void **state)
{
	char err[GW_ERR_MAX];
	struct gw_profile *p;
	struct gw_sim_opts o;
	struct gw_model *m;

	(void)state;
	assert_int_equal(gw_profile_parse("steady:890", &p, err), 0);
	gw_sim_opts_default(&o);
	o.profile = p;
	o.model = GW_MODEL_PLANAR;
	o.rate_hz = 150; /* more than 64 steps per sample */
	assert_int_equal(gw_model_new(&cfg, &o, &m, err), -EINVAL);
	assert_non_null(strstr(err, "rate 150 Hz too low"));
	gw_profile_free(p);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_params_file),
		cmocka_unit_test(test_geometry),
		cmocka_unit_test(test_rigid_body),
		cmocka_unit_test(test_modes_closed_form),
		cmocka_unit_test(test_modes_fitted),
		cmocka_unit_test(test_energy_balance),
		cmocka_unit_test(test_speed_squared),
		cmocka_unit_test(test_spall_one_flank),
		cmocka_unit_test(test_severity_monotonic),
		cmocka_unit_test(test_crack_severity_monotonic),
		cmocka_unit_test(test_mesh_line),
		cmocka_unit_test(test_step_convergence),
		cmocka_unit_test(test_low_rate),
		cmocka_unit_test(test_rejects),
	};

	return cmocka_run_group_tests(tests, setup, NULL);
}
