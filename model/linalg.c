#include "linalg.h"

#include <errno.h>
#include <math.h>
#include <string.h>

int gw_chol_factor(const double *a, double *l, size_t n)
{
	for (size_t j = 0; j < n; j++) {
		double d = a[j * n + j];

		for (size_t k = 0; k < j; k++)
			d -= l[j * n + k] * l[j * n + k];
		if (!(d > 0.0))
			return -EDOM;
		d = sqrt(d);
		l[j * n + j] = d;
		for (size_t i = j + 1; i < n; i++) {
			double s = a[i * n + j];

			for (size_t k = 0; k < j; k++)
				s -= l[i * n + k] * l[j * n + k];
			l[i * n + j] = s / d;
		}
		for (size_t i = 0; i < j; i++)
			l[i * n + j] = 0.0;
	}
	return 0;
}

void gw_chol_solve(const double *l, double *b, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		double s = b[i];

		for (size_t k = 0; k < i; k++)
			s -= l[i * n + k] * b[k];
		b[i] = s / l[i * n + i];
	}
	for (size_t i = n; i-- > 0;) {
		double s = b[i];

		for (size_t k = i + 1; k < n; k++)
			s -= l[k * n + i] * b[k];
		b[i] = s / l[i * n + i];
	}
}

/* Cyclic Jacobi: slow for big n, but exact to rounding and simple for the 12 x 12 model. */
int gw_jacobi_eigen(double *a, double *w, double *v, size_t n)
{
	memset(v, 0, n * n * sizeof *v);
	for (size_t i = 0; i < n; i++)
		v[i * n + i] = 1.0;
	for (int sweep = 0; sweep < 100; sweep++) {
		double off = 0.0, diag = 0.0;

		for (size_t i = 0; i < n; i++) {
			diag += a[i * n + i] * a[i * n + i];
			for (size_t j = i + 1; j < n; j++)
				off += a[i * n + j] * a[i * n + j];
		}
		if (off <= 1e-30 * diag)
			goto sorted;
		for (size_t p = 0; p < n; p++) {
			for (size_t q = p + 1; q < n; q++) {
				const double apq = a[p * n + q];

				if (apq == 0.0)
					continue;
				const double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
				const double t = (theta >= 0 ? 1.0 : -1.0) /
					(fabs(theta) + sqrt(theta * theta + 1.0));
				const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;

				for (size_t k = 0; k < n; k++) {
					const double akp = a[k * n + p], akq = a[k * n + q];

					a[k * n + p] = c * akp - s * akq;
					a[k * n + q] = s * akp + c * akq;
				}
				for (size_t k = 0; k < n; k++) {
					const double apk = a[p * n + k], aqk = a[q * n + k];

					a[p * n + k] = c * apk - s * aqk;
					a[q * n + k] = s * apk + c * aqk;
				}
				for (size_t k = 0; k < n; k++) {
					const double vkp = v[k * n + p], vkq = v[k * n + q];

					v[k * n + p] = c * vkp - s * vkq;
					v[k * n + q] = s * vkp + c * vkq;
				}
			}
		}
	}
	return -EDOM;
sorted:
	for (size_t i = 0; i < n; i++)
		w[i] = a[i * n + i];
	/* selection sort keeps eigenvector columns with their values */
	for (size_t i = 0; i < n; i++) {
		size_t m = i;

		for (size_t j = i + 1; j < n; j++)
			if (w[j] < w[m])
				m = j;
		if (m == i)
			continue;
		double t = w[i];

		w[i] = w[m];
		w[m] = t;
		for (size_t k = 0; k < n; k++) {
			t = v[k * n + i];
			v[k * n + i] = v[k * n + m];
			v[k * n + m] = t;
		}
	}
	return 0;
}
