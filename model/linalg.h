/* Small dense linear algebra for the lumped-mass model (n up to a few dozen).
 *
 * Matrices are row-major n x n arrays of double. Nothing allocates; callers pass scratch.
 * Cholesky: A = L L^T for symmetric positive definite A, L stored in the lower triangle
 * (the upper triangle of the output is zeroed). Jacobi: all eigenpairs of a symmetric matrix,
 * eigenvalues ascending, eigenvectors as columns of V. */
#ifndef GW_LINALG_H
#define GW_LINALG_H

#include <stddef.h>

/* 0, or -EDOM when A is not positive definite (a pivot <= 0). a and l may be the same. */
int gw_chol_factor(const double *a, double *l, size_t n);

/* Solve L L^T x = b in place (b becomes x). */
void gw_chol_solve(const double *l, double *b, size_t n);

/* Eigenvalues w (ascending) and eigenvectors V (column j belongs to w[j]) of symmetric a.
 * a is destroyed. 0, or -EDOM when the sweeps do not converge. */
int gw_jacobi_eigen(double *a, double *w, double *v, size_t n);

#endif
