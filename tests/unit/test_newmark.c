/* Newmark-beta and the small dense linear algebra against closed forms. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "linalg.h"
#include "newmark.h"

/* Step force F0 on m x'' + c x' + k x = F0 from rest:
 * x(t) = F0/k [1 - e^{-z w t} (cos wd t + z / sqrt(1 - z^2) sin wd t)]. */
static void test_sdof_step_response(void **state)
{
	const double m = 2.0, k = 8.0e4, zeta = 0.05;
	const double w = sqrt(k / m), c = 2.0 * zeta * m * w, wd = w * sqrt(1 - zeta * zeta);
	const double f0 = 10.0, period = 2 * M_PI / w, dt = period / 200.0;
	struct gw_newmark nm;
	double keff[1], inv[1], scratch[1], q = 0, v = 0, a = f0 / m, max_err = 0;
	const double kk[1] = { k }, mm[1] = { m }, cc[1] = { c }, ff[1] = { f0 };

	(void)state;
	assert_int_equal(gw_newmark_init(&nm, dt, 0.25, 0.5), 0);
	gw_newmark_keff(&nm, kk, mm, cc, keff, 1);
	assert_int_equal(gw_newmark_invert(keff, inv, scratch, 1), 0);
	for (int i = 1; i <= 4000; i++) {
		const double t = i * dt;
		const double x = f0 / k * (1 - exp(-zeta * w * t) *
			(cos(wd * t) + zeta / sqrt(1 - zeta * zeta) * sin(wd * t)));

		gw_newmark_step(&nm, inv, mm, cc, ff, &q, &v, &a, 1);
		if (fabs(q - x) > max_err)
			max_err = fabs(q - x);
	}
	/* period error (w dt)^2 / 12 = 8e-5 per period, 20 periods: well under 1 % of F0/k */
	if (max_err > 0.005 * f0 / k)
		fail_msg("max error %g m vs static %g m", max_err, f0 / k);
	/* settles on the static deflection */
	assert_true(fabs(q - f0 / k) < 0.01 * f0 / k);
}

/* Undamped free vibration: average acceleration keeps the amplitude exactly (no numerical
 * damping) and lengthens the period by about (w dt)^2 / 12. */
static void test_sdof_free_vibration(void **state)
{
	const double m = 1.0, k = 1.0e6, w = sqrt(k / m), period = 2 * M_PI / w;
	const double dt = period / 20.0;
	struct gw_newmark nm;
	double keff[1], inv[1], scratch[1], q = 1e-3, v = 0, a = -k * q / m;
	const double kk[1] = { k }, mm[1] = { m }, cc[1] = { 0 }, ff[1] = { 0 };
	double peak = 0, last_cross = 0, prev = q;
	int crossings = 0;
	double first_cross = 0;

	(void)state;
	gw_newmark_init(&nm, dt, 0.25, 0.5);
	gw_newmark_keff(&nm, kk, mm, cc, keff, 1);
	gw_newmark_invert(keff, inv, scratch, 1);
	for (int i = 1; i <= 20 * 50; i++) {
		gw_newmark_step(&nm, inv, mm, cc, ff, &q, &v, &a, 1);
		if (fabs(q) > peak)
			peak = fabs(q);
		if (prev > 0 && q <= 0) {
			const double tc = (i - 1 + prev / (prev - q)) * dt;

			if (!crossings)
				first_cross = tc;
			last_cross = tc;
			crossings++;
		}
		prev = q;
	}
	/* energy: amplitude never grows (and never decays below the sampled peak) */
	assert_true(peak <= 1e-3 * (1 + 1e-9));
	assert_true(fabs(0.5 * k * q * q + 0.5 * m * v * v - 0.5 * k * 1e-6) < 1e-9 * 0.5 * k * 1e-6 * 1e3);
	const double measured = (last_cross - first_cross) / (crossings - 1);
	const double wdt = w * dt, expected = period * (1 + wdt * wdt / 12.0);

	if (fabs(measured - expected) > 0.002 * period)
		fail_msg("period %g, expected %g (exact %g)", measured, expected, period);
}

/* The compressed-row step gives the dense step's result, for the 12-DOF fast path and another
 * size: a chain of masses and springs with its tridiagonal C. */
static void check_csr(size_t n)
{
	double k[144], c[144], keff[144], inv[144], scratch[144], mm[12], f[12];
	double q1[12], v1[12], a1[12], q2[12], v2[12], a2[12];
	struct gw_newmark nm;
	static struct gw_csr csr;

	for (size_t i = 0; i < n * n; i++)
		k[i] = 0;
	for (size_t i = 0; i < n; i++) {
		mm[i] = 1.0 + 0.1 * (double)i;
		f[i] = (double)(i % 3);
		q1[i] = q2[i] = 1e-3 * (double)i;
		v1[i] = v2[i] = a1[i] = a2[i] = 0;
		k[i * n + i] = 2e6;
		if (i + 1 < n)
			k[i * n + i + 1] = k[(i + 1) * n + i] = -1e6;
	}
	for (size_t i = 0; i < n * n; i++)
		c[i] = 1e-4 * k[i];
	gw_newmark_init(&nm, 1e-4, 0.25, 0.5);
	gw_newmark_keff(&nm, k, mm, c, keff, n);
	assert_int_equal(gw_newmark_invert(keff, inv, scratch, n), 0);
	assert_int_equal(gw_csr_from_dense(c, n, &csr), 0);
	assert_int_equal(csr.nnz, 3 * n - 2);
	for (int s = 0; s < 50; s++) {
		gw_newmark_step(&nm, inv, mm, c, f, q1, v1, a1, n);
		gw_newmark_step_csr(&nm, inv, mm, &csr, f, q2, v2, a2, n);
	}
	for (size_t i = 0; i < n; i++)
		assert_true(fabs(q1[i] - q2[i]) <= 1e-12 * (fabs(q1[i]) + 1e-9));
}

static void test_csr_step(void **state)
{
	(void)state;
	check_csr(12);
	check_csr(7);
}

static void test_newmark_rejects_bad_parameters(void **state)
{
	struct gw_newmark nm;

	(void)state;
	assert_int_equal(gw_newmark_init(&nm, 0, 0.25, 0.5), -EINVAL);
	assert_int_equal(gw_newmark_init(&nm, 1e-3, 0.25, 0.4), -EINVAL);
	assert_int_equal(gw_newmark_init(&nm, 1e-3, 0, 0.5), -EINVAL);
}

/* A = [4 2 0; 2 5 1; 0 1 3]: solve A x = b for x = (1, -1, 2) and invert. */
static void test_cholesky(void **state)
{
	const double a[9] = { 4, 2, 0, 2, 5, 1, 0, 1, 3 };
	double l[9], b[3] = { 4 * 1 + 2 * -1, 2 * 1 + 5 * -1 + 1 * 2, -1 + 3 * 2 };
	double inv[9], scratch[9];
	const double notpd[4] = { 1, 2, 2, 1 };

	(void)state;
	assert_int_equal(gw_chol_factor(a, l, 3), 0);
	gw_chol_solve(l, b, 3);
	assert_true(fabs(b[0] - 1) < 1e-12 && fabs(b[1] + 1) < 1e-12 && fabs(b[2] - 2) < 1e-12);
	assert_int_equal(gw_newmark_invert(a, inv, scratch, 3), 0);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			double s = 0;

			for (int k = 0; k < 3; k++)
				s += a[i * 3 + k] * inv[k * 3 + j];
			assert_true(fabs(s - (i == j)) < 1e-12);
		}
	assert_int_equal(gw_chol_factor(notpd, l, 2), -EDOM);
}

/* The free-free chain of three unit masses and unit springs: eigenvalues 0, 1, 3. */
static void test_jacobi(void **state)
{
	double a[9] = { 1, -1, 0, -1, 2, -1, 0, -1, 1 }, w[3], v[9];

	(void)state;
	assert_int_equal(gw_jacobi_eigen(a, w, v, 3), 0);
	assert_true(fabs(w[0]) < 1e-12);
	assert_true(fabs(w[1] - 1) < 1e-12);
	assert_true(fabs(w[2] - 3) < 1e-12);
	/* rigid-body vector (1, 1, 1) / sqrt 3 */
	for (int i = 0; i < 3; i++)
		assert_true(fabs(fabs(v[i * 3]) - 1 / sqrt(3)) < 1e-9);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_sdof_step_response),
		cmocka_unit_test(test_sdof_free_vibration),
		cmocka_unit_test(test_csr_step),
		cmocka_unit_test(test_newmark_rejects_bad_parameters),
		cmocka_unit_test(test_cholesky),
		cmocka_unit_test(test_jacobi),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
