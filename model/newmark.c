#include "newmark.h"

#include <errno.h>

#include "linalg.h"

int gw_newmark_init(struct gw_newmark *nm, double dt, double beta, double gamma)
{
	if (!(dt > 0) || !(beta > 0) || !(gamma >= 0.5))
		return -EINVAL;
	*nm = (struct gw_newmark){
		.dt = dt, .beta = beta, .gamma = gamma,
		.a0 = 1.0 / (beta * dt * dt),
		.a1 = gamma / (beta * dt),
		.a2 = 1.0 / (beta * dt),
		.a3 = 1.0 / (2.0 * beta) - 1.0,
		.a4 = gamma / beta - 1.0,
		.a5 = dt / 2.0 * (gamma / beta - 2.0),
		.a6 = dt * (1.0 - gamma),
		.a7 = gamma * dt,
	};
	return 0;
}

void gw_newmark_keff(const struct gw_newmark *nm, const double *k, const double *m_diag,
		     const double *c, double *keff, size_t n)
{
	for (size_t i = 0; i < n * n; i++)
		keff[i] = k[i] + nm->a1 * c[i];
	for (size_t i = 0; i < n; i++)
		keff[i * n + i] += nm->a0 * m_diag[i];
}

int gw_newmark_invert(const double *keff, double *inv, double *scratch, size_t n)
{
	double col[64];
	int r;

	if (n > sizeof col / sizeof col[0])
		return -EINVAL;
	r = gw_chol_factor(keff, scratch, n);
	if (r < 0)
		return r;
	for (size_t j = 0; j < n; j++) {
		for (size_t i = 0; i < n; i++)
			col[i] = i == j ? 1.0 : 0.0;
		gw_chol_solve(scratch, col, n);
		for (size_t i = 0; i < n; i++)
			inv[i * n + j] = col[i];
	}
	return 0;
}

int gw_csr_from_dense(const double *c, size_t n, struct gw_csr *out)
{
	if (n > 64)
		return -E2BIG;
	out->n = n;
	out->nnz = 0;
	for (size_t i = 0; i < n; i++) {
		out->row[i] = (int)out->nnz;
		for (size_t j = 0; j < n; j++) {
			if (c[i * n + j] == 0.0)
				continue;
			if (out->nnz >= GW_CSR_MAX)
				return -E2BIG;
			out->col[out->nnz] = (int)j;
			out->val[out->nnz++] = c[i * n + j];
		}
	}
	out->row[n] = (int)out->nnz;
	return 0;
}

/* The step in three parts, inlined with a compile-time n for the rig's 12 DOF (unrolled and
 * vectorised by the compiler: about twice the speed of the run-time n loop) and with a
 * run-time n otherwise. */
static inline __attribute__((always_inline)) void
step_begin(const struct gw_newmark *nm, const double *restrict m_diag,
	   const double *restrict f, const double *restrict q, const double *restrict v,
	   const double *restrict a, double *restrict rhs, double *restrict w, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		w[i] = nm->a1 * q[i] + nm->a4 * v[i] + nm->a5 * a[i];
		rhs[i] = f[i] + m_diag[i] * (nm->a0 * q[i] + nm->a2 * v[i] + nm->a3 * a[i]);
	}
}

/* C and keff^-1 are symmetric: column j is row j, and column-wise products (axpy) have no
 * reduction chain, so they pipeline and vectorise without reassociation. */
static inline __attribute__((always_inline)) void
add_sym_product(const double *restrict c, const double *restrict x, double *restrict y,
		size_t n)
{
	for (size_t j = 0; j < n; j++) {
		const double *restrict cj = c + j * n;
		const double xj = x[j];

		for (size_t i = 0; i < n; i++)
			y[i] += cj[i] * xj;
	}
}

static inline __attribute__((always_inline)) void
step_end(const struct gw_newmark *nm, const double *restrict keff_inv,
	 const double *restrict rhs, double *restrict w, double *restrict q,
	 double *restrict v, double *restrict a, size_t n)
{
	for (size_t i = 0; i < n; i++)
		w[i] = 0.0;
	add_sym_product(keff_inv, rhs, w, n);
	for (size_t i = 0; i < n; i++) {
		const double a_new = nm->a0 * (w[i] - q[i]) - nm->a2 * v[i] - nm->a3 * a[i];

		v[i] += nm->a6 * a[i] + nm->a7 * a_new;
		a[i] = a_new;
		q[i] = w[i];
	}
}

static inline __attribute__((always_inline)) void
step_dense(const struct gw_newmark *nm, const double *restrict keff_inv,
	   const double *restrict m_diag, const double *restrict c, const double *restrict f,
	   double *restrict q, double *restrict v, double *restrict a, size_t n)
{
	double rhs[64], w[64];

	step_begin(nm, m_diag, f, q, v, a, rhs, w, n);
	add_sym_product(c, w, rhs, n);
	step_end(nm, keff_inv, rhs, w, q, v, a, n);
}

static inline __attribute__((always_inline)) void
step_csr(const struct gw_newmark *nm, const double *restrict keff_inv,
	 const double *restrict m_diag, const struct gw_csr *c, const double *restrict f,
	 double *restrict q, double *restrict v, double *restrict a, size_t n)
{
	double rhs[64], w[64];

	step_begin(nm, m_diag, f, q, v, a, rhs, w, n);
	for (size_t i = 0; i < n; i++) {
		double s = 0.0;

		for (int k = c->row[i]; k < c->row[i + 1]; k++)
			s += c->val[k] * w[c->col[k]];
		rhs[i] += s;
	}
	step_end(nm, keff_inv, rhs, w, q, v, a, n);
}

void gw_newmark_step(const struct gw_newmark *nm, const double *restrict keff_inv,
		     const double *restrict m_diag, const double *restrict c,
		     const double *restrict f, double *restrict q, double *restrict v,
		     double *restrict a, size_t n)
{
	if (n == 12)
		step_dense(nm, keff_inv, m_diag, c, f, q, v, a, 12);
	else if (n <= 64)
		step_dense(nm, keff_inv, m_diag, c, f, q, v, a, n);
}

void gw_newmark_step_csr(const struct gw_newmark *nm, const double *restrict keff_inv,
			 const double *restrict m_diag, const struct gw_csr *c,
			 const double *restrict f, double *restrict q, double *restrict v,
			 double *restrict a, size_t n)
{
	if (n == 12)
		step_csr(nm, keff_inv, m_diag, c, f, q, v, a, 12);
	else if (n == 36) /* the planar model of the 3-planet rig */
		step_csr(nm, keff_inv, m_diag, c, f, q, v, a, 36);
	else if (n <= 64)
		step_csr(nm, keff_inv, m_diag, c, f, q, v, a, n);
}
