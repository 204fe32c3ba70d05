#include "cot.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define LEVELS 9           /* input rate and 8 halvings */
#define HB_H GW_COT_HALFBAND_H /* half-band half-length: 23 taps, 6 nonzero pairs */
#define ZC 10              /* interpolation kernel zero crossings each side */
#define TAB_PER_ZC 512
#define RHO_LEVEL 0.8      /* use the coarsest level where cutoff <= 0.8 of its Nyquist */
#define RHO_MIN 0.05       /* below this at the coarsest level the cutoff is held (slow speed) */
#define MAX_TAPS (2 * ZC * 20 + 4) /* 2 ZC / RHO_MIN + 4, a multiple of 4 */
/* pairs of the kernel's table (fill_pairs): the kernel, then zeros up to 3 taps past its edge
 * at rho 0.9, where the last taps of a whole vector reach */
#define TS_PAIRS ((ZC + 3) * TAB_PER_ZC)

/* GNU vector extensions: the compiler's own vector arithmetic, SSE2 on the x86-64 baseline */
typedef float v4sf __attribute__((vector_size(16)));
typedef double v2df __attribute__((vector_size(16)));

static inline v4sf load4(const float *p)
{
	v4sf v;

	memcpy(&v, p, sizeof v);
	return v;
}

/* Lanes i, j, k, l of the 8 of a and b (a's first) */
#ifdef __clang__
#define GW_SHUFFLE4(a, b, i, j, k, l) __builtin_shufflevector(a, b, i, j, k, l)
#else
typedef int32_t v4si_idx __attribute__((vector_size(16)));
#define GW_SHUFFLE4(a, b, i, j, k, l) __builtin_shuffle(a, b, (v4si_idx){ i, j, k, l })
#endif

struct level {
	float *buf;        /* n_channels mirrored rings of 2 * cap floats */
	uint64_t cap, mask;
	uint64_t n;        /* samples produced at this level since the epoch's start */
};

struct gw_cot {
	struct gw_cot_opts o;
	double cutoff_order;
	struct level lev[LEVELS];
	float hb[HB_H + 1];          /* half-band taps h[0..H], h[i] = 0 for even i > 0 */
	float tab[ZC * TAB_PER_ZC + 2];
	float ts[2 * TS_PAIRS];      /* tab[k] and tab[k + 1] - tab[k] side by side */
	float w[MAX_TAPS];
	uint64_t pushed;             /* stream samples ever pushed */
	uint64_t base;               /* stream index of ring sample 0 */
	uint64_t tacho_epoch;
	bool started;
	double theta0;
	uint64_t k;
	unsigned level;              /* the last angle sample's level: where the search starts */
	uint64_t epoch, overruns;
};

static double bessel_i0(double x)
{
	double sum = 1, term = 1;

	for (int k = 1; k < 50; k++) {
		term *= (x / (2 * k)) * (x / (2 * k));
		sum += term;
		if (term < 1e-17 * sum)
			break;
	}
	return sum;
}

static double kaiser(double u, double beta) /* u in [-1, 1] */
{
	double a = 1 - u * u;

	return a <= 0 ? 0 : bessel_i0(beta * sqrt(a)) / bessel_i0(beta);
}

static double sinc(double x)
{
	return x == 0 ? 1 : sin(M_PI * x) / (M_PI * x);
}

void gw_cot_halfband(float hb[GW_COT_HALFBAND_H + 1])
{
	for (int i = 0; i <= HB_H; i++)
		hb[i] = (float)(i == 0 ? 0.5
			       : (i % 2 ? 0.5 * sinc(0.5 * i) * kaiser((double)i / (HB_H + 1), 7.0)
					: 0));
}

/* Shared kernel table: sinc(v) * kaiser(v / ZC), v = i / TAB_PER_ZC. beta 7.0: about 70 dB. */
static void fill_table(float *tab)
{
	for (int i = 0; i <= ZC * TAB_PER_ZC; i++) {
		double v = (double)i / TAB_PER_ZC;

		tab[i] = (float)(sinc(v) * kaiser(v / ZC, 7.0));
	}
	tab[ZC * TAB_PER_ZC + 1] = 0;
}

static inline float kernel(const float *tab, double v)
{
	double x = v * TAB_PER_ZC;
	int i = (int)x;

	if (i >= ZC * TAB_PER_ZC)
		return 0;
	float f = (float)(x - i);

	return tab[i] + f * (tab[i + 1] - tab[i]);
}

/* The table as pairs (tab[k], tab[k + 1] - tab[k]): one look-up finds both, and the pairs
 * from k = ZC * TAB_PER_ZC to TS_PAIRS are (0, 0), so that positions at the kernel's edge and
 * past it read zero without a test. */
static void fill_pairs(const float *tab, float *ts)
{
	for (int k = 0; k <= ZC * TAB_PER_ZC; k++) {
		ts[2 * k] = tab[k];
		ts[2 * k + 1] = tab[k + 1] - tab[k];
	}
	for (int k = ZC * TAB_PER_ZC + 1; k < TS_PAIRS; k++) {
		ts[2 * k] = 0;
		ts[2 * k + 1] = 0;
	}
}

/* kernel(tab, |lo + i - centre| rho) for i < nt, from the pairs (fill_pairs): the arithmetic
 * in a loop the compiler vectorises, the table look-ups after it, both in whole vectors.
 * The same to the bit as kernel() once centre >= 2^9: lo - centre and every lo - centre + i
 * are then exact (below 2^9 in size, in steps of centre's last bit, 2^-43 or more), and
 * the one product by rho 2^9 is the product by rho then by 2^9. Nearer the ring's start
 * lo - centre + i may round once more, in its last bit.
 * |lo + i - centre| <= ZC / rho + 3 (the whole vectors' last taps) and rho <= 0.9 keep
 * every index below TS_PAIRS. */
static void kernel_taps(const float *ts, int64_t lo, double centre, double rho, int nt,
			float *restrict w)
{
	int idx[MAX_TAPS];
	float fr[MAX_TAPS];
	const double a = (double)lo - centre, step = rho * TAB_PER_ZC;
	const int n4 = (nt + 3) & ~3; /* in whole vectors: no scalar tail (MAX_TAPS % 4 == 0) */

	for (int i = 0; i < n4; i++) {
		const double x = fabs(a + (double)i) * step;
		const int k = (int)x;

		idx[i] = 2 * k;
		fr[i] = (float)(x - k);
	}
	/* four pairs at a time, split into values and slopes: w[nt .. n4) are written too
	 * (zeros from the padding), never read */
	for (int i = 0; i + 4 <= n4; i += 4) {
		double q[4];

		for (int u = 0; u < 4; u++)
			memcpy(&q[u], ts + idx[i + u], sizeof q[u]);
		const v2df d01 = { q[0], q[1] }, d23 = { q[2], q[3] };
		v4sf t0, t1;

		memcpy(&t0, &d01, sizeof t0);
		memcpy(&t1, &d23, sizeof t1);
		const v4sf val = GW_SHUFFLE4(t0, t1, 0, 2, 4, 6), sl = GW_SHUFFLE4(t0, t1, 1, 3, 5, 7);
		const v4sf r = val + load4(fr + i) * sl;

		memcpy(w + i, &r, sizeof r);
	}
}

int gw_cot_new(const struct gw_cot_opts *o, struct gw_cot **out)
{
	struct gw_cot *c;
	int spr = o->samples_per_rev;

	if (!(o->rate_hz > 0) || o->n_channels < 1 || o->n_channels > 64 || spr < 8 ||
	    (spr & (spr - 1)) || !(o->max_order > 0) || o->max_order > 0.45 * spr ||
	    o->cutoff_order < 0 || o->cutoff_order > 0.5 * spr || o->history_s < 0)
		return -EINVAL;
	c = calloc(1, sizeof *c);
	if (!c)
		return -ENOMEM;
	c->o = *o;
	c->cutoff_order = o->cutoff_order > 0 ? o->cutoff_order : 0.5 * spr;
	if (c->cutoff_order < o->max_order)
		c->cutoff_order = o->max_order;
	double hist = o->history_s > 0 ? o->history_s : 4.0;
	uint64_t cap = 1024;

	while ((double)cap < hist * o->rate_hz)
		cap <<= 1;
	for (int l = 0; l < LEVELS; l++) {
		struct level *lv = &c->lev[l];

		/* at least 1024: a half-band batch reads 2 BATCH + 2 H contiguous samples */
		lv->cap = cap >> l < 1024 ? 1024 : cap >> l;
		lv->mask = lv->cap - 1;
		lv->buf = malloc(o->n_channels * 2 * lv->cap * sizeof(float));
		if (!lv->buf) {
			gw_cot_free(c);
			return -ENOMEM;
		}
		/* zero and touch every page now, not on the hot path */
		memset(lv->buf, 0, o->n_channels * 2 * lv->cap * sizeof(float));
	}
	gw_cot_halfband(c->hb);
	fill_table(c->tab);
	fill_pairs(c->tab, c->ts);
	*out = c;
	return 0;
}

void gw_cot_free(struct gw_cot *c)
{
	if (!c)
		return;
	for (int l = 0; l < LEVELS; l++)
		free(c->lev[l].buf);
	free(c);
}

void gw_cot_restart(struct gw_cot *c)
{
	c->started = false;
	c->k = 0;
	c->epoch++;
}

void gw_cot_reset(struct gw_cot *c)
{
	for (int l = 0; l < LEVELS; l++) {
		memset(c->lev[l].buf, 0, c->o.n_channels * 2 * c->lev[l].cap * sizeof(float));
		c->lev[l].n = 0;
	}
	c->base = c->pushed;
	c->started = false;
	c->k = 0;
	c->epoch++;
}

static inline float *ring(const struct level *lv, size_t ch)
{
	return lv->buf + ch * 2 * lv->cap;
}

/* Level l sample j = half-band of level l-1 around its sample 2j (zero phase), so level l
 * sample j sits at ring time j * 2^l. Computable once sample 2j + H of level l-1 exists;
 * samples before the ring's start read as zeros (the rings start zeroed).
 * With H odd, the centre tap of output k sits on an odd sample of the run starting at 2 j0 - H
 * and every other nonzero tap on an even one: the run is split into its even and odd samples
 * so that four outputs at a time are plain vector arithmetic (GNU vector extensions). */
#define BATCH 256
static void halfband(const float *hb, const float *run, size_t nj, float *out)
{
	float even[BATCH + HB_H + 4], odd[BATCH + HB_H + 4];
	const size_t ne = nj + HB_H;     /* even samples needed: k + (H + i) / 2 <= nj - 1 + H */

	size_t m = 0;

	for (; m + 4 <= ne; m += 4) {
		const v4sf a = load4(run + 2 * m), b = load4(run + 2 * m + 4);
		const v4sf e = GW_SHUFFLE4(a, b, 0, 2, 4, 6), o = GW_SHUFFLE4(a, b, 1, 3, 5, 7);

		memcpy(even + m, &e, sizeof e);
		memcpy(odd + m, &o, sizeof o);
	}
	for (; m < ne; m++) {
		even[m] = run[2 * m];
		odd[m] = run[2 * m + 1];
	}
	size_t k = 0;

	for (; k + 4 <= nj; k += 4) {
		v4sf acc = hb[0] * load4(odd + k + (HB_H - 1) / 2);

#pragma GCC unroll 6
		for (int i = 1; i <= HB_H; i += 2)
			acc += hb[i] * (load4(even + k + (HB_H - i) / 2) +
					load4(even + k + (HB_H + i) / 2));
		memcpy(out + k, &acc, sizeof acc);
	}
	for (; k < nj; k++) {
		float acc = hb[0] * odd[k + (HB_H - 1) / 2];

		for (int i = 1; i <= HB_H; i += 2)
			acc += hb[i] * (even[k + (HB_H - i) / 2] + even[k + (HB_H + i) / 2]);
		out[k] = acc;
	}
}

/* n samples into a mirrored ring from position j on: both copies, in at most two runs */
static void mirror_store(const struct level *lv, float *restrict dst, uint64_t j,
			 const float *restrict v, size_t n)
{
	while (n) {
		const size_t pos = (size_t)(j & lv->mask);
		const size_t run = n < lv->cap - pos ? n : (size_t)(lv->cap - pos);

		memcpy(dst + pos, v, run * sizeof(float));
		memcpy(dst + pos + lv->cap, v, run * sizeof(float));
		v += run;
		j += run;
		n -= run;
	}
}

static void cascade(struct gw_cot *c)
{
	float out[BATCH];

	for (int l = 1; l < LEVELS; l++) {
		struct level *up = &c->lev[l - 1], *lv = &c->lev[l];

		if (up->n < 2 * lv->n + HB_H + 1)
			break; /* nothing new here, hence nothing below either */
		uint64_t j1 = (up->n - HB_H - 1) / 2 + 1;

		for (size_t ch = 0; ch < c->o.n_channels; ch++) {
			const float *r = ring(up, ch);
			float *dst = ring(lv, ch);

			for (uint64_t j = lv->n; j < j1;) {
				size_t nj = j1 - j < BATCH ? (size_t)(j1 - j) : BATCH;

				if (2 * j < HB_H) {
					/* the first outputs: taps before the ring's start are zeros */
					float acc = c->hb[0] * r[2 * j];

					for (int i = 1; i <= HB_H; i += 2)
						acc += c->hb[i] * ((2 * j >= (uint64_t)i
									    ? r[2 * j - (uint64_t)i]
									    : 0) +
								   r[2 * j + (uint64_t)i]);
					out[0] = acc;
					nj = 1;
				} else {
					/* the mirror keeps 2 nj + 2 H samples contiguous */
					halfband(c->hb, r + ((2 * j - HB_H) & up->mask), nj, out);
				}
				mirror_store(lv, dst, j, out, nj);
				j += nj;
			}
		}
		lv->n = j1;
	}
}

void gw_cot_push(struct gw_cot *c, const float *x, size_t frames, size_t stride,
		 const int *map)
{
	struct level *l0 = &c->lev[0];

	/* In slices, so that the cascade reads every level before it is overwritten: at most
	 * half the input's ring (a slice gives every deeper level at most 512 new samples, and
	 * their rings hold 1024 at least). As long as that allows: the deeper levels get few
	 * outputs per slice and each call of the half-band has its fixed cost, so that slices of
	 * 256 frames cost the cascade a third more per input sample than slices of 1024. */
	const size_t slice = l0->cap / 2 < 1024 ? (size_t)(l0->cap / 2) : 1024;

	while (frames) {
		size_t n = frames < slice ? frames : slice;

		/* a column at a time: the slice's rows (16 KiB) stay in the L1 cache, and a
		 * strided copy with a fixed column is a tight loop where a loop over the
		 * channels inside the rows was not */
		for (size_t ch = 0; ch < c->o.n_channels; ch++) {
			const float *restrict src = x + map[ch];
			float *restrict dst = ring(l0, ch);

			/* straight into the first copy, in at most two runs, then the second
			 * copy from it: one pass less than through a column buffer */
			for (size_t done = 0; done < n;) {
				const size_t pos = (size_t)((l0->n + done) & l0->mask);
				const size_t run = n - done < l0->cap - pos ? n - done
									 : (size_t)(l0->cap - pos);
				const float *restrict s0 = src + done * stride;

#pragma GCC unroll 4
				for (size_t f = 0; f < run; f++)
					dst[pos + f] = s0[f * stride];
				memcpy(dst + l0->cap + pos, dst + pos, run * sizeof(float));
				done += run;
			}
		}
		l0->n += n;
		c->pushed += n;
		cascade(c);
		x += n * stride;
		frames -= n;
	}
}

uint64_t gw_cot_pushed(const struct gw_cot *c)
{
	return c->pushed;
}

uint64_t gw_cot_epoch(const struct gw_cot *c)
{
	return c->epoch;
}

uint64_t gw_cot_overruns(const struct gw_cot *c)
{
	return c->overruns;
}

const float *gw_cot_history(const struct gw_cot *c, size_t ch, uint64_t from, uint64_t to)
{
	const struct level *l0 = &c->lev[0];

	if (from < c->base || to < from)
		return NULL;
	uint64_t a = from - c->base, b = to - c->base;

	if (b > l0->n || b - a > l0->cap || a + l0->cap < l0->n)
		return NULL;
	return ring(l0, ch) + (a & l0->mask);
}

/* Lane i of v as a float, through an integer shuffle: pshufd moves a lane to the bottom
 * without the copy that shufps needs first. */
typedef int32_t v4si __attribute__((vector_size(16)));
#ifdef __clang__
#define GW_SPLAT4(b, i) __builtin_shufflevector(b, b, i, i, i, i)
#else
#define GW_SPLAT4(b, i) __builtin_shuffle(b, (v4si){ i, i, i, i })
#endif
#define GW_LANE(v, i)                                          \
	__extension__({                                        \
		v4si b_;                                       \
		v4sf r_;                                       \
		memcpy(&b_, &(v), sizeof b_);                  \
		b_ = GW_SPLAT4(b_, i);                         \
		memcpy(&r_, &b_, sizeof r_);                   \
		r_[0];                                         \
	})

static inline float dot_add4(float acc, v4sf pr)
{
	acc += pr[0];
	acc += GW_LANE(pr, 1);
	acc += GW_LANE(pr, 2);
	return acc + GW_LANE(pr, 3);
}

/* y[q] = rho * sum_i w[i] r_q[off + i] for the nq (a constant, 1 to 4) channels from ch0
 * on, each sum in the order of i as one float: the same to the bit as a plain loop, whatever
 * the channel's neighbours or how the input was pushed. The products of four taps are one
 * vector product (each channel's ring is contiguous in i, the weights too); only their sum
 * is one by one. */
static inline __attribute__((always_inline)) void dot(const float *restrict w,
						      const struct level *lv, uint64_t off,
						      size_t ch0, int nq, int nt, double rho,
						      float *restrict y)
{
	const float *restrict p0 = ring(lv, ch0) + off;
	const float *restrict p1 = nq > 1 ? ring(lv, ch0 + 1) + off : p0;
	const float *restrict p2 = nq > 2 ? ring(lv, ch0 + 2) + off : p0;
	const float *restrict p3 = nq > 3 ? ring(lv, ch0 + 3) + off : p0;
	float a0 = 0, a1 = 0, a2 = 0, a3 = 0;
	int i = 0;

	for (; i + 4 <= nt; i += 4) {
		const v4sf wv = load4(w + i);

		a0 = dot_add4(a0, wv * load4(p0 + i));
		if (nq > 1)
			a1 = dot_add4(a1, wv * load4(p1 + i));
		if (nq > 2)
			a2 = dot_add4(a2, wv * load4(p2 + i));
		if (nq > 3)
			a3 = dot_add4(a3, wv * load4(p3 + i));
	}
	for (; i < nt; i++) {
		a0 += w[i] * p0[i];
		if (nq > 1)
			a1 += w[i] * p1[i];
		if (nq > 2)
			a2 += w[i] * p2[i];
		if (nq > 3)
			a3 += w[i] * p3[i];
	}
	y[0] = (float)(rho * a0);
	if (nq > 1)
		y[1] = (float)(rho * a1);
	if (nq > 2)
		y[2] = (float)(rho * a2);
	if (nq > 3)
		y[3] = (float)(rho * a3);
}

static void restart(struct gw_cot *c, struct gw_tacho *t)
{
	c->tacho_epoch = gw_tacho_epoch(t);
	c->started = false;
	c->k = 0;
	c->epoch++;
}

size_t gw_cot_run(struct gw_cot *c, struct gw_tacho *t, float *y, struct gw_cot_sample *s,
		  size_t max)
{
	const double fs = c->o.rate_hz, spr = c->o.samples_per_rev;
	size_t got = 0;

	while (got < max) {
		if (gw_tacho_epoch(t) != c->tacho_epoch)
			restart(c, t);
		if (!c->started) {
			double from = gw_tacho_known_from(t), rps;

			if (!isfinite(from) || gw_tacho_angle(t, from, &c->theta0, &rps) < 0)
				break;
			c->started = true;
		}
		double theta = c->theta0 + (double)c->k / spr, ts, rps;

		if (gw_tacho_time_at(t, theta, &ts, &rps) < 0)
			break;
		double rho0 = 2 * c->cutoff_order * rps / fs;
		/* the largest l with rho0 2^l <= RHO_LEVEL (0 if none): rho0 2^l grows with l, so
		 * the search may start from the last sample's level, which it mostly is */
		int l = c->level < LEVELS ? (int)c->level : 0;

		while (l > 0 && rho0 * (double)(1u << l) > RHO_LEVEL)
			l--;
		while (l + 1 < LEVELS && rho0 * (double)(2u << l) <= RHO_LEVEL)
			l++;
		c->level = (unsigned)l;
		double rho = rho0 * (double)(1u << l);

		if (rho > 0.9)
			rho = 0.9;
		if (rho < RHO_MIN)
			rho = RHO_MIN;
		const struct level *lv = &c->lev[l];
		double centre = (ts * fs - (double)c->base) / (double)(1u << l), hw = ZC / rho;
		/* ceil and floor by truncation (|centre| + hw is far below 2^63), cheaper than
		 * libm's without SSE4.1 */
		const double lo_x = centre - hw, hi_x = centre + hw;
		int64_t lo = (int64_t)lo_x, hi = (int64_t)hi_x;

		lo += (double)lo < lo_x;
		hi -= (double)hi > hi_x;
		const double lo_d = (double)lo, hi_d = (double)hi;

		if (hi_d >= (double)lv->n)
			break; /* wait for input */
		if (lo_d + (double)lv->cap < (double)lv->n + 1) {
			/* The tacho lagged more than the history: these samples are gone. */
			c->overruns++;
			gw_tacho_reset(t);
			continue;
		}
		int nt = (int)(hi - lo + 1);

		if (nt > MAX_TAPS)
			nt = MAX_TAPS;
		kernel_taps(c->ts, lo, centre, rho, nt, c->w);
		const size_t nch = c->o.n_channels;
		size_t ch0 = 0;

		if (lo >= 0) {
			const uint64_t off = (uint64_t)lo & lv->mask;

			for (; ch0 + 4 <= nch; ch0 += 4)
				dot(c->w, lv, off, ch0, 4, nt, rho, y + got * nch + ch0);
			switch (nch - ch0) {
			case 3:
				dot(c->w, lv, off, ch0, 3, nt, rho, y + got * nch + ch0);
				break;
			case 2:
				dot(c->w, lv, off, ch0, 2, nt, rho, y + got * nch + ch0);
				break;
			case 1:
				dot(c->w, lv, off, ch0, 1, nt, rho, y + got * nch + ch0);
				break;
			}
			ch0 = nch;
		}
		/* the kernel runs off the ring's start: taps before it read nothing */
		for (size_t ch = ch0; ch < nch; ch++) {
			const float *r = ring(lv, ch);
			float acc = 0;

			for (int i = 0; i < nt; i++)
				if (lo + i >= 0)
					acc += c->w[i] * r[(uint64_t)(lo + i) & lv->mask];
			y[got * nch + ch] = (float)(rho * acc);
		}
		if (s) {
			s[got].k = c->k;
			s[got].t_s = ts;
			s[got].rev_per_s = rps;
			double cons = floor(ts * fs) + 1;

			s[got].consumed = cons > 0 ? (uint64_t)cons : 0;
		}
		gw_tacho_release(t, ts);
		c->k++;
		got++;
	}
	return got;
}

static float shared_tab[ZC * TAB_PER_ZC + 2];
static pthread_once_t shared_once = PTHREAD_ONCE_INIT;

static void fill_shared(void)
{
	fill_table(shared_tab);
}

void gw_cot_resample_fixed(const float *x, size_t n, double start, double step, float *y,
			   size_t m)
{
	pthread_once(&shared_once, fill_shared);
	const float *tab = shared_tab;
	double rho = 0.9 * (step > 1 ? 1 / step : 1), hw = ZC / rho;

	for (size_t i = 0; i < m; i++) {
		double centre = start + (double)i * step, acc = 0;
		long lo = (long)ceil(centre - hw), hi = (long)floor(centre + hw);

		for (long j = lo; j <= hi; j++)
			if (j >= 0 && (size_t)j < n)
				acc += kernel(tab, fabs((double)j - centre) * rho) * x[j];
		y[i] = (float)(rho * acc);
	}
}
