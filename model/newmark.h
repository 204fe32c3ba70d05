/* Newmark-beta time integration of M q'' + C q' + K(t) q = F(t), M diagonal.
 *
 * Effective-stiffness form (Bathe, Finite Element Procedures, Table 9.3): every step solves
 *   (K(t+dt) + a0 M + a1 C) q(t+dt) = F(t+dt) + M (a0 q + a2 v + a3 a) + C (a1 q + a4 v + a5 a)
 * with the caller's inverse of the effective matrix, so that a caller whose K(t) takes few
 * distinct values can cache them. An explicit inverse is safe here: a0 M = 4 M / dt^2 dominates
 * K_eff at any honest step, so K_eff is well conditioned, and a dense mat-vec is several times
 * faster than two triangular solves at this size. beta = 1/4, gamma = 1/2 (average acceleration) is
 * unconditionally stable and has no numerical damping; its period error is about
 * (omega dt)^2 / 12, which sets the step. Nothing allocates. */
#ifndef GW_NEWMARK_H
#define GW_NEWMARK_H

#include <stddef.h>

struct gw_newmark {
	double dt, beta, gamma;
	double a0, a1, a2, a3, a4, a5, a6, a7;
};

/* -EINVAL unless dt > 0, beta > 0, gamma >= 0.5 (the stable family). */
int gw_newmark_init(struct gw_newmark *nm, double dt, double beta, double gamma);

/* keff = k + a0 diag(m) + a1 c (all n x n row-major; keff may alias k). */
void gw_newmark_keff(const struct gw_newmark *nm, const double *k, const double *m_diag,
		     const double *c, double *keff, size_t n);

/* keff^-1 into inv (n x n, n <= 64) through its Cholesky factor; scratch n x n.
 * 0, -EDOM (not positive definite) or -EINVAL (n too big). */
int gw_newmark_invert(const double *keff, double *inv, double *scratch, size_t n);

/* Advance q, v, a by one step (n <= 64). keff_inv: inverse of keff at t+dt; f: load at t+dt. */
void gw_newmark_step(const struct gw_newmark *nm, const double *restrict keff_inv,
		     const double *restrict m_diag, const double *restrict c,
		     const double *restrict f, double *restrict q, double *restrict v,
		     double *restrict a, size_t n);

/* C in compressed-row form: the model's C = alpha M + beta K_mean has 60 non-zeros of 144. */
#define GW_CSR_MAX 4096
struct gw_csr {
	size_t n, nnz;
	int row[65];                /* row i's entries: [row[i], row[i + 1]) */
	int col[GW_CSR_MAX];
	double val[GW_CSR_MAX];
};

/* -E2BIG when c has more than GW_CSR_MAX non-zeros or n > 64. */
int gw_csr_from_dense(const double *c, size_t n, struct gw_csr *out);

/* gw_newmark_step with C as gw_csr. */
void gw_newmark_step_csr(const struct gw_newmark *nm, const double *restrict keff_inv,
			 const double *restrict m_diag, const struct gw_csr *c,
			 const double *restrict f, double *restrict q, double *restrict v,
			 double *restrict a, size_t n);

#endif
