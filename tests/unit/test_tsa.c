/* TSA: noise reduction, regular/residual/difference split, gear metrics on known signals. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

#include "conf/config.h"
#include "dsp/metrics.h"
#include "dsp/tsa.h"
#include "signals.h"

#define SPR 256

static double rms_diff(const double *a, const double *b, size_t n)
{
	double s = 0;

	for (size_t i = 0; i < n; i++)
		s += (a[i] - b[i]) * (a[i] - b[i]);
	return sqrt(s / (double)n);
}

/* A periodic signal plus white noise of RMS sigma: the TSA's error is sigma / sqrt(revs),
 * for 4, 16, 64 and 256 revolutions (within 15 %, the spread of an RMS of 256 samples). */
static void test_noise_reduction(void **state)
{
	const size_t max_revs = 256;
	float *x = malloc(max_revs * SPR * sizeof(float));
	double clean[SPR], avg[SPR];
	uint64_t rng = 777;
	const double sigma = 1.0;

	(void)state;
	for (size_t i = 0; i < SPR; i++)
		clean[i] = 0.7 * sin(2 * M_PI * 20 * (double)i / SPR) +
			   0.2 * cos(2 * M_PI * 3 * (double)i / SPR);
	for (size_t r = 0; r < max_revs; r++)
		for (size_t i = 0; i < SPR; i++)
			x[r * SPR + i] = (float)(clean[i] + sigma * sig_gauss(&rng));
	for (size_t revs = 4; revs <= max_revs; revs *= 4) {
		gw_tsa_average(x, SPR, revs, avg);
		double e = rms_diff(avg, clean, SPR), expect = sigma / sqrt((double)revs);

		print_message("%3zu revs: error %.4f, 1/sqrt(revs) %.4f\n", revs, e, expect);
		assert_float_equal(e / expect, 1.0, 0.15);
	}
	free(x);
}

/* mesh order 20: regular keeps shaft orders 1-2, mesh harmonics 20, 40 ... and +/-1
 * sidebands; residual drops shaft orders and mesh harmonics only; difference = TSA -
 * regular. */
static void test_signals(void **state)
{
	struct gw_tsa_opts o = { .spr = SPR, .mesh_order = 20, .n_shaft_harmonics = 2,
				 .n_sidebands = 1 };
	struct gw_tsa *t;
	double tsa[SPR], reg[SPR], res[SPR], dif[SPR], amp[SPR / 2 + 1];
	double want_reg[SPR], want_res[SPR], want_dif[SPR];

	(void)state;
	assert_int_equal(gw_tsa_new(&o, &t), 0);
	for (size_t i = 0; i < SPR; i++) {
		double th = 2 * M_PI * (double)i / SPR;
		double shaft = 0.3 * sin(th), mesh = 1.0 * sin(20 * th) + 0.25 * cos(40 * th);
		double sb1 = 0.1 * sin(21 * th), sb3 = 0.05 * sin(23 * th), other = 0.02 * sin(7 * th);

		tsa[i] = 0.5 + shaft + mesh + sb1 + sb3 + other;
		want_reg[i] = shaft + mesh + sb1;
		want_res[i] = sb1 + sb3 + other;
		want_dif[i] = sb3 + other;
	}
	gw_tsa_signals(t, tsa, reg, res, dif, amp);
	assert_true(rms_diff(reg, want_reg, SPR) < 1e-12);
	assert_true(rms_diff(res, want_res, SPR) < 1e-12);
	assert_true(rms_diff(dif, want_dif, SPR) < 1e-12);
	assert_float_equal(amp[20], 1.0, 1e-12);
	assert_float_equal(amp[40], 0.25, 1e-12);

	struct gw_gear_metrics g;
	double var;

	gw_metrics_central_moment(res, SPR, 2, &var);
	gw_metrics_gear(tsa, reg, res, dif, amp, SPR, 20, 3, var, &g);
	/* hand values: SER = (0.1 + 0.05) / 1, SI = (0 + 0.1) / 2, ER = rms(dif) / rms(reg) */
	assert_float_equal(g.ser, 0.15, 1e-9);
	assert_float_equal(g.si, 0.05, 1e-9);
	double rd = sqrt((0.05 * 0.05 + 0.02 * 0.02) / 2);
	double rr = sqrt((0.3 * 0.3 + 1 + 0.25 * 0.25 + 0.1 * 0.1) / 2);

	assert_float_equal(g.er, rd / rr, 1e-9);
	double mx = -1e9, mn = 1e9;

	for (size_t i = 0; i < SPR; i++) {
		mx = tsa[i] > mx ? tsa[i] : mx;
		mn = tsa[i] < mn ? tsa[i] : mn;
	}
	/* FM0: peak-to-peak over the mesh harmonics' amplitudes 1 + 0.25 (+ 0 at 60, 80 ...) */
	assert_float_equal(g.fm0, (mx - mn) / 1.25, 1e-9);
	/* NA4 with this record as the whole history equals the residual's kurtosis */
	double r4 = gw_metrics_central_moment(res, SPR, 4, NULL);

	assert_float_equal(g.na4, r4 / (var * var), 1e-9);
	gw_tsa_free(t);
}

/* FM4 of a Gaussian difference signal is its kurtosis: 3 (mean of 40 records, each of 4096
 * samples: standard error about 0.012). M6A -> 15, M8A -> 105 (Gaussian moments). */
static void test_fm4_gaussian(void **state)
{
	const size_t n = 4096;
	double *d = malloc(n * sizeof(double)), fm4 = 0, m6a = 0;
	uint64_t rng = 4242;
	struct gw_gear_metrics g;
	double *zeros = calloc(n / 2 + 1, sizeof(double));

	(void)state;
	for (int rec = 0; rec < 40; rec++) {
		for (size_t i = 0; i < n; i++)
			d[i] = sig_gauss(&rng);
		gw_metrics_gear(d, d, d, d, zeros, n, 1, 0, 1, &g);
		fm4 += g.fm4 / 40;
		m6a += g.m6a / 40;
	}
	print_message("FM4 %.4f M6A %.3f\n", fm4, m6a);
	assert_float_equal(fm4, 3.0, 0.06);
	assert_float_equal(m6a, 15.0, 1.5);
	free(d);
	free(zeros);
}

/* A single tooth impulse in the difference signal drives FM4 far above 3. */
static void test_fm4_impulse(void **state)
{
	double d[SPR], zeros[SPR / 2 + 1] = { 0 };
	struct gw_gear_metrics g;
	uint64_t rng = 5;

	(void)state;
	for (size_t i = 0; i < SPR; i++)
		d[i] = 0.1 * sig_gauss(&rng) + (i == 100 ? 3.0 : 0);
	gw_metrics_gear(d, d, d, d, zeros, SPR, 1, 0, 1, &g);
	assert_true(g.fm4 > 50);
}

static double wrap(double x) /* to [-0.5, 0.5) */
{
	return x - floor(x + 0.5);
}

/* Three planets passing a ring sensor (Gaussian sensitivity around where each passes), each
 * with its ring mesh; planet 2 has a damaged tooth 5 and the sun a damaged tooth 3, each a
 * bump while that tooth meshes. Planet p sits p/3 of a turn ahead of planet 1 on the carrier,
 * so it faces the sensor at carrier angle sensor - p/3, as in the model. Planet separation
 * puts tooth 5's bump in planet 2's average only (not planet 3's: the numbering follows the
 * carrier's direction), and tooth 3's in the sun's. */
static void test_planet_separation(void **state)
{
	const int zs = 16, zp = 24, zr = 65, np = 3;
	const size_t revs = 96, spr = 512, per_tooth = 10;
	const double sensor = 0.1;
	float *x = malloc(revs * spr * sizeof(float));
	double *pl = malloc(np * zp * per_tooth * sizeof(double));
	double *sun = malloc(zs * per_tooth * sizeof(double));
	double *work = malloc((np + 1) * zp * per_tooth * sizeof(double));
	struct gw_tsa_planet_opts o = { .zs = zs, .zp = zp, .zr = zr, .n_planets = np,
					.sensor_rev = sensor, .spr_out = zp * per_tooth };

	(void)state;
	for (size_t i = 0; i < revs * spr; i++) {
		double th = (double)i / spr, v = 0;

		for (int p = 0; p < np; p++) {
			double psi = (double)p / np, d = wrap(th - sensor + psi);
			double g = exp(-d * d / (2 * 0.05 * 0.05));
			double beta = zr * (th - psi) / zp, tooth = (beta - floor(beta)) * zp;
			double sig = (psi - zr * th / zs), stooth = (sig - floor(sig)) * zs;

			v += g * sin(2 * M_PI * zr * th + 2 * M_PI * p * zr / np);
			if (p == 1)
				v += g * 3 * exp(-(tooth - 5.5) * (tooth - 5.5) / (2 * 0.1 * 0.1));
			v += g * 2 * exp(-(stooth - 3.5) * (stooth - 3.5) / (2 * 0.1 * 0.1));
		}
		x[i] = (float)v;
	}
	assert_int_equal(gw_tsa_planets(x, spr, revs, &o, pl, NULL, work), 0);
	/* bump height over the average of the other teeth' centres, per planet */
	for (int p = 0; p < np; p++) {
		const double *a = pl + (size_t)p * zp * per_tooth;
		double others = 0;

		for (int t = 0; t < zp; t++)
			if (t != 5)
				others += a[t * per_tooth + per_tooth / 2] / (zp - 1);
		double bump = a[5 * per_tooth + per_tooth / 2] - others;

		print_message("planet %d: tooth 5 stands %.3f above the others\n", p + 1, bump);
		if (p == 1)
			assert_true(bump > 1.0);
		else
			assert_true(fabs(bump) < 0.2);
	}
	o.spr_out = zs * per_tooth;
	assert_int_equal(gw_tsa_planets(x, spr, revs, &o, pl, sun, work), 0);
	double others = 0;

	for (int t = 0; t < zs; t++)
		if (t != 3)
			others += sun[t * per_tooth + per_tooth / 2] / (zs - 1);
	print_message("sun: tooth 3 stands %.3f above the others\n",
		      sun[3 * per_tooth + per_tooth / 2] - others);
	assert_true(sun[3 * per_tooth + per_tooth / 2] - others > 0.7);
	o.n_planets = 0;
	assert_int_equal(gw_tsa_planets(x, spr, revs, &o, pl, sun, work), -EINVAL);
	free(x);
	free(pl);
	free(sun);
	free(work);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_noise_reduction),
		cmocka_unit_test(test_signals),
		cmocka_unit_test(test_fm4_gaussian),
		cmocka_unit_test(test_fm4_impulse),
		cmocka_unit_test(test_planet_separation),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
