#include "metrics.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dsp/ospec.h"

void gw_metrics_moments_init(struct gw_metrics_moments *m)
{
	memset(m, 0, sizeof *m);
}

/* Four lanes of sums (sample i of the call in lane i mod 4), added together at the end: four
 * independent chains of double additions in vector registers (pairs of two lanes: the
 * baseline's 16-byte vectors, which the compiler keeps in registers where it spills 32-byte
 * ones), where one chain would wait on every addition. The sums differ from a single chain's
 * only in their rounding (about 1e-16 relative). */
typedef double v2df __attribute__((vector_size(16)));
typedef float v4sf __attribute__((vector_size(16)));

/* Lanes 0 and 1 of a float vector as doubles, and lanes 2 and 3 moved down: on x86-64 one
 * cvtps2pd and one movhlps (SSE2, the baseline). gcc builds a vector of converted elements,
 * or converts a two-float vector, lane by lane through scalar registers: 42 instructions per
 * four samples in the loop below instead of 31. The values are the same either way. */
#ifdef __SSE2__
#include <emmintrin.h>
static inline v2df lo_to_double(v4sf x)
{
	return (v2df)_mm_cvtps_pd((__m128)x);
}
#define GW_HI_HALF(x) ((v4sf)_mm_movehl_ps((__m128)(x), (__m128)(x)))
#else
static inline v2df lo_to_double(v4sf x)
{
	return (v2df){ x[0], x[1] };
}
#define GW_HI_HALF(x) ((v4sf){ (x)[2], (x)[3], (x)[2], (x)[3] })
#endif
typedef int32_t v4si __attribute__((vector_size(16)));

void gw_metrics_moments_add(struct gw_metrics_moments *m, const float *x, size_t n)
{
	v2df s1a = { 0 }, s2a = { 0 }, s3a = { 0 }, s4a = { 0 };
	v2df s1b = { 0 }, s2b = { 0 }, s3b = { 0 }, s4b = { 0 };
	const v4si abs_mask = { 0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff };
	v4sf mx4 = { 0 };
	float mx = 0;
	size_t i = 0;

	for (; i + 4 <= n; i += 4) {
		v4sf xs;

		memcpy(&xs, x + i, sizeof xs);
		const v2df va = lo_to_double(xs), vb = lo_to_double(GW_HI_HALF(xs));
		const v2df qa = va * va, qb = vb * vb;
		const v4sf a = (v4sf)((v4si)xs & abs_mask);
		/* a NaN sample is never the maximum, as in a scalar comparison */
		const v4si gt = a > mx4;

		s1a += va;
		s1b += vb;
		s2a += qa;
		s2b += qb;
		s3a += qa * va;
		s3b += qb * vb;
		s4a += qa * qa;
		s4b += qb * qb;
		mx4 = (v4sf)(((v4si)a & gt) | ((v4si)mx4 & ~gt));
	}
	double t1 = (s1a[0] + s1a[1]) + (s1b[0] + s1b[1]);
	double t2 = (s2a[0] + s2a[1]) + (s2b[0] + s2b[1]);
	double t3 = (s3a[0] + s3a[1]) + (s3b[0] + s3b[1]);
	double t4 = (s4a[0] + s4a[1]) + (s4b[0] + s4b[1]);

	for (int k = 0; k < 4; k++)
		mx = mx4[k] > mx ? mx4[k] : mx;
	for (; i < n; i++) {
		const double v = x[i], v2 = v * v;

		t1 += v;
		t2 += v2;
		t3 += v2 * v;
		t4 += v2 * v2;
		mx = fabsf(x[i]) > mx ? fabsf(x[i]) : mx;
	}
	m->n += (double)n;
	m->sum += t1;
	m->sum2 += t2;
	m->sum3 += t3;
	m->sum4 += t4;
	if ((double)mx > m->max_abs)
		m->max_abs = mx;
}

void gw_metrics_moments_merge(struct gw_metrics_moments *m, const struct gw_metrics_moments *o)
{
	m->n += o->n;
	m->sum += o->sum;
	m->sum2 += o->sum2;
	m->sum3 += o->sum3;
	m->sum4 += o->sum4;
	if (o->max_abs > m->max_abs)
		m->max_abs = o->max_abs;
}

void gw_metrics_time_stats(const struct gw_metrics_moments *m, struct gw_time_stats *s)
{
	memset(s, 0, sizeof *s);
	if (m->n < 1)
		return;
	double n = m->n, mu = m->sum / n, e2 = m->sum2 / n, e3 = m->sum3 / n, e4 = m->sum4 / n;
	double var = e2 - mu * mu;
	/* fourth central moment from raw moments */
	double c4 = e4 - 4 * mu * e3 + 6 * mu * mu * e2 - 3 * mu * mu * mu * mu;

	s->mean = mu;
	s->rms = sqrt(e2);
	s->peak = m->max_abs;
	s->crest = s->rms > 0 ? s->peak / s->rms : 0;
	s->kurtosis = var > 0 ? c4 / (var * var) : 0;
}

double gw_metrics_central_moment(const double *x, size_t n, int p, double *variance)
{
	double mu = 0, v = 0, mp = 0;

	if (!n) {
		if (variance)
			*variance = 0;
		return 0;
	}
	for (size_t i = 0; i < n; i++)
		mu += x[i];
	mu /= (double)n;
	for (size_t i = 0; i < n; i++) {
		double d = x[i] - mu, d2 = d * d;

		v += d2;
		mp += pow(d, p);
	}
	if (variance)
		*variance = v / (double)n;
	return mp / (double)n;
}

static double rms(const double *x, size_t n)
{
	double s = 0;

	for (size_t i = 0; i < n; i++)
		s += x[i] * x[i];
	return n ? sqrt(s / (double)n) : 0;
}

/* normalised moment M_p / var^(p/2) */
static double norm_moment(const double *x, size_t n, int p)
{
	double var, mp = gw_metrics_central_moment(x, n, p, &var);

	return var > 0 ? mp / pow(var, p / 2.0) : 0;
}

void gw_metrics_gear(const double *tsa, const double *regular, const double *residual,
		     const double *difference, const double *amp, size_t spr, int mesh_order,
		     int n_sidebands, double residual_var_avg, struct gw_gear_metrics *g)
{
	const size_t nb = spr / 2 + 1, mo = (size_t)mesh_order;
	double mx = tsa[0], mn = tsa[0], mesh_sum = 0;

	memset(g, 0, sizeof *g);
	for (size_t i = 1; i < spr; i++) {
		if (tsa[i] > mx)
			mx = tsa[i];
		if (tsa[i] < mn)
			mn = tsa[i];
	}
	for (size_t m = mo; m < nb; m += mo)
		mesh_sum += amp[m];
	g->fm0 = mesh_sum > 0 ? (mx - mn) / mesh_sum : 0;
	g->fm4 = norm_moment(difference, spr, 4);
	g->m6a = norm_moment(difference, spr, 6);
	g->m8a = norm_moment(difference, spr, 8);
	double rvar, r4 = gw_metrics_central_moment(residual, spr, 4, &rvar);

	g->na4 = residual_var_avg > 0 ? r4 / (residual_var_avg * residual_var_avg) : 0;
	g->tsa_rms = rms(tsa, spr);
	g->regular_rms = rms(regular, spr);
	g->residual_rms = rms(residual, spr);
	g->difference_rms = rms(difference, spr);
	g->er = g->regular_rms > 0 ? g->difference_rms / g->regular_rms : 0;
	double sb = 0;

	for (int k = 1; k <= n_sidebands; k++) {
		if (mo + (size_t)k < nb)
			sb += amp[mo + (size_t)k];
		if ((size_t)k < mo)
			sb += amp[mo - (size_t)k];
	}
	g->ser = amp[mo] > 0 ? sb / amp[mo] : 0;
	g->si = mo + 1 < nb ? (amp[mo - 1] + amp[mo + 1]) / 2 : 0;
}

const char *gw_family_name(enum gw_family f)
{
	static const char *const names[GW_FAMILY_COUNT] = { "sun", "planet", "ring", "pp" };

	return f < GW_FAMILY_COUNT ? names[f] : "?";
}

static size_t add_line(struct gw_sideband_line *l, size_t n, double order, int m, int k, int j)
{
	if (order <= 0 || n >= GW_FAMILY_MAX_LINES)
		return n;
	memset(&l[n], 0, sizeof l[n]);
	l[n].carrier_order = order;
	l[n].m = m;
	l[n].k = k;
	l[n].j = j;
	return n + 1;
}

static int mod(int a, int n)
{
	int r = a % n;

	return r < 0 ? r + n : r;
}

size_t gw_metrics_family_lines(const struct gw_gearbox *g, enum gw_family f, int n_mesh,
			       int n_sb, struct gw_sideband_line *lines)
{
	const int zr = g->zr, n = g->n_planets > 0 ? g->n_planets : 1;
	size_t c = 0;

	if (n_mesh > GW_MAX_MESH_HARMONICS)
		n_mesh = GW_MAX_MESH_HARMONICS;
	if (n_sb > GW_MAX_SIDEBANDS)
		n_sb = GW_MAX_SIDEBANDS;
	for (int m = 1; m <= n_mesh; m++) {
		for (int k = -n_sb; k <= n_sb; k++) {
			if (!k)
				continue;
			double mz = (double)m * zr;

			switch (f) {
			case GW_FAMILY_SUN: {
				int r = mod(m * zr - k, n), j1 = -r, j2 = n - r;

				if (r == 0)
					j1 = j2 = 0;
				double base = mz + k * (double)zr / g->zs;

				if (abs(j1) <= abs(j2))
					c = add_line(lines, c, base + j1, m, k, j1);
				if (abs(j2) <= abs(j1) && j2 != j1)
					c = add_line(lines, c, base + j2, m, k, j2);
				break;
			}
			case GW_FAMILY_PLANET:
				for (int j = n > 1 ? -1 : 0; j <= (n > 1 ? 1 : 0); j++)
					c = add_line(lines, c, mz + k * (double)zr / g->zp + j, m,
						     k, j);
				break;
			case GW_FAMILY_RING:
				c = add_line(lines, c, mz + (double)(k * n), m, k, 0);
				break;
			case GW_FAMILY_PP: {
				int r = mod(m * zr, n), j;

				if (k > 0)
					j = (r ? n - r : n) + (k - 1) * n;
				else
					j = (r ? -r : -n) + (k + 1) * n;
				c = add_line(lines, c, mz + j, m, k, j);
				break;
			}
			case GW_FAMILY_COUNT:
				break;
			}
		}
	}
	return c;
}

double gw_metrics_db(double num, double den)
{
	if (!(num > 0))
		return -300;
	if (!(den > 0))
		return 300;
	return 20 * log10(num / den);
}

/* A line at ref order `order`: at its bin of the rectangular spectrum when it falls on one
 * (leakage-free, see metrics.h), else the Hann reading within half a bin. */
static double read_line(const struct gw_family_spectrum *s, double order, bool *on_bin)
{
	const double pos = order * s->bins_per_order;
	const double bin = round(pos);
	double o, a;

	*on_bin = false;
	if (s->rect && fabs(pos - bin) < 1e-3 && bin >= 0 && bin < (double)s->n_bins) {
		*on_bin = true;
		return s->rect[(size_t)bin];
	}
	if (gw_ospec_peak(s->hann, s->n_bins, s->bins_per_order, order, 0.5 / s->bins_per_order,
			  &o, &a) < 0)
		return 0;
	return a;
}

/* Can family f put a line within tol carrier orders of order? (metrics.h: "shared") */
static bool in_comb(const struct gw_gearbox *g, const struct gw_sideband_family *fam,
		    enum gw_family f, int n_sb, double order, double tol)
{
	double step = 0;

	if (f == GW_FAMILY_SUN)
		step = (double)g->zr / g->zs;
	else if (f == GW_FAMILY_PLANET)
		step = (double)g->zr / g->zp;
	if (step > 0) {
		for (int k = -n_sb; k <= n_sb; k++) {
			double r = order - k * step;

			if (k && fabs(r - round(r)) < tol)
				return true;
		}
		return false;
	}
	for (size_t q = 0; q < fam[f].n_lines; q++)
		if (fabs(fam[f].line[q].carrier_order - order) < tol)
			return true;
	return false;
}

void gw_metrics_families_read(const struct gw_gearbox *g, const struct gw_family_spectrum *s,
			      int n_mesh, int n_sb, double tsa_rms, struct gw_mesh_lines *mesh,
			      struct gw_sideband_family fam[GW_FAMILY_COUNT])
{
	const int n = g->n_planets > 0 ? g->n_planets : 1;
	const double cpr = s->ref_per_carrier;
	/* one bin, in carrier orders */
	const double bin_c = 1 / (s->bins_per_order * cpr);
	double mesh_e = 0;
	bool on;

	if (n_mesh > GW_MAX_MESH_HARMONICS)
		n_mesh = GW_MAX_MESH_HARMONICS;
	if (n_sb > GW_MAX_SIDEBANDS)
		n_sb = GW_MAX_SIDEBANDS;
	memset(mesh, 0, sizeof *mesh);
	for (int m = 1; m <= n_mesh; m++) {
		const double mz = (double)m * g->zr;

		mesh->gmf_amp[m - 1] = read_line(s, mz * cpr, &on);
		mesh->ref_order[m - 1] = mz;
		for (int j = -n; j <= n; j++) {
			double a = read_line(s, (mz + j) * cpr, &on);

			if (a > mesh->ref_amp[m - 1]) {
				mesh->ref_amp[m - 1] = a;
				mesh->ref_order[m - 1] = mz + j;
			}
		}
		mesh_e += mesh->ref_amp[m - 1] * mesh->ref_amp[m - 1];
	}
	mesh_e = sqrt(mesh_e);
	for (int f = 0; f < GW_FAMILY_COUNT; f++) {
		fam[f].family = (enum gw_family)f;
		fam[f].n_lines = gw_metrics_family_lines(g, (enum gw_family)f, n_mesh, n_sb,
							 fam[f].line);
	}
	for (int f = 0; f < GW_FAMILY_COUNT; f++) {
		double e = 0, ex = 0;

		for (size_t i = 0; i < fam[f].n_lines; i++) {
			struct gw_sideband_line *l = &fam[f].line[i];

			l->amp = read_line(s, l->carrier_order * cpr, &l->on_bin);
			const double tol = (l->on_bin ? 0.5 : 1.5) * bin_c;

			for (int o = 0; o < GW_FAMILY_COUNT && !l->shared; o++)
				if (o != f)
					l->shared = in_comb(g, fam, (enum gw_family)o, n_sb,
							    l->carrier_order, tol);
			l->db_re_mesh = gw_metrics_db(l->amp, mesh->ref_amp[l->m - 1]);
			l->db_re_tsa = gw_metrics_db(l->amp, tsa_rms);
			e += l->amp * l->amp;
			if (!l->shared)
				ex += l->amp * l->amp;
		}
		fam[f].energy = sqrt(e);
		fam[f].db_re_mesh = gw_metrics_db(fam[f].energy, mesh_e);
		fam[f].db_re_tsa = gw_metrics_db(fam[f].energy, tsa_rms);
		fam[f].excl_db_re_mesh = gw_metrics_db(sqrt(ex), mesh_e);
	}
}

void gw_metrics_families(const struct gw_gearbox *g, const double *amp, size_t n_bins,
			 double bins_per_order, double ref_per_carrier, int n_mesh, int n_sb,
			 double tsa_rms, double *mesh_amp,
			 struct gw_sideband_family fam[GW_FAMILY_COUNT])
{
	const struct gw_family_spectrum s = { .hann = amp, .n_bins = n_bins,
					      .bins_per_order = bins_per_order,
					      .ref_per_carrier = ref_per_carrier };
	struct gw_mesh_lines ml;

	gw_metrics_families_read(g, &s, n_mesh, n_sb, tsa_rms, &ml, fam);
	memcpy(mesh_amp, ml.gmf_amp, sizeof ml.gmf_amp);
}
