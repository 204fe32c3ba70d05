#include "tacholess.h"

#include <complex.h>
#include <errno.h>
#include <fftw3.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define FD_TARGET 800.0      /* decimated rate, Hz (about) */
#define LP_S 0.4             /* moving-average length, s */
#define NFFT 1024            /* ridge frame, decimated samples */
#define HOP 64               /* ridge frames every so many decimated samples */
#define RING 1024            /* decimated history (>= NFFT, > G + Q) */
#define RMASK (RING - 1)
#define KNOT_EVERY 8         /* decimated samples per angle knot and oscillator update */
#define Q_S 0.1              /* frequency from the phase over this */
#define SNR_LOCK_DB 10.0     /* a seed needs this */
#define SNR_LOST_DB 8.0      /* locked below this (smoothed) for LOST_S: lost */
#define LOST_S 0.5
#define HINT_TOL 0.03        /* a locked tracker this far off the hint ... */
#define HINT_S 0.5           /* ... for this long re-seeds */
#define SEARCH_BINS 2        /* a candidate's line within so many bins of where expected */
#define NOISE_HZ 40.0
#define GLIDE_S 1.0          /* the oscillator reaches its aim in about this */        /* the median of +- this around a line is its noise floor */

enum state { IDLE, SEEKING, LOCKING, LOCKED };

struct gw_tacholess {
	struct gw_tacholess_opts o;
	double fs, fd;
	size_t D, L, G, Q;
	enum state st;
	/* heterodyne and boxcar */
	uint64_t n;               /* input samples pushed */
	uint64_t m;               /* decimated samples made */
	/* two chains over the decimated sample's input samples, by the parity of their
	 * position in it: its even ones summed into acc with the oscillator ph, its odd ones
	 * into acc2 with ph2, each phasor advanced by step2, the oscillator's step squared */
	double complex acc, acc2, ph, ph2, step2;
	size_t acc_n;
	double psi0;              /* oscillator phase at the current decimated sample's first
				   * input sample, cycles */
	double f_nco;             /* Hz */
	/* decimated history: baseband and the oscillator's phase at each sample's centre */
	double complex z[RING];
	double psi_c[RING];
	/* three moving averages */
	double complex ma[3][RING];
	double complex sum[3];
	size_t ma_in;             /* samples into the first stage since the restart */
	/* the line's phase */
	double phi;               /* unwrapped baseband phase, radians */
	bool have_phi;
	double Phi[RING];         /* line phase at output index j (cycles) */
	uint64_t out_n;           /* outputs made since lock (index of the next) */
	double f_meas, f_prev, slope;
	double glide;             /* the oscillator's rate of change, Hz/s */
	bool have_f;
	/* seeding */
	double hint_rpm, seek_f_in, seek_order, seek_tol;
	double hint_t, hint_slope;    /* the hint's time and rate of change (rpm/s) */
	double hint_ratio;            /* the line's frequency over order x hint, at the seed */
	size_t seek_count, lock_wait;
	uint64_t aim_m;           /* where the seed aimed the oscillator at the line */
	int track;                /* index of the tracked order, -1: none */
	double rpm, snr_db;
	double rpm_now;           /* rpm extrapolated to the newest sample */
	double off_since;         /* since when the hints disagree, NaN: they agree */
	double low_s;
	/* ridge FFT */
	double win[NFFT];
	double complex *buf;      /* NFFT, FFTW's alignment: its vector codelets need it */
	fftw_plan plan;           /* buf to buf, forward */
	double pow_[NFFT], scratch[NFFT];
	size_t since_fft;
	struct gw_tacho *angle;
};

int gw_tacholess_new(const struct gw_tacholess_opts *o, struct gw_tacholess **out)
{
	struct gw_tacholess *t;
	struct gw_tacho_opts to;
	int r;

	if (!(o->rate_hz >= 2 * FD_TARGET) || o->n_orders < 1 ||
	    o->n_orders > GW_TACHOLESS_MAX_ORDERS || !(o->ratio > 0) || !(o->min_rpm > 0))
		return -EINVAL;
	for (size_t i = 0; i < o->n_orders; i++)
		if (!(o->orders[i] > 0))
			return -EINVAL;
	t = calloc(1, sizeof *t);
	if (!t)
		return -ENOMEM;
	t->o = *o;
	t->fs = o->rate_hz;
	t->D = (size_t)lround(o->rate_hz / FD_TARGET);
	t->fd = t->fs / (double)t->D;
	t->L = (size_t)lround(LP_S * t->fd) | 1;   /* odd: a whole-sample delay */
	t->G = 3 * (t->L - 1) / 2;
	t->Q = (size_t)lround(Q_S * t->fd);
	if (t->L >= RING || t->G + t->Q + KNOT_EVERY >= RING) {
		free(t);
		return -EINVAL;
	}
	for (size_t i = 0; i < NFFT; i++)
		t->win[i] = 0.5 - 0.5 * cos(2 * M_PI * (double)i / NFFT);
	t->buf = fftw_alloc_complex(NFFT);
	t->plan = t->buf ? fftw_plan_dft_1d(NFFT, t->buf, t->buf, FFTW_FORWARD, FFTW_ESTIMATE)
			 : NULL;
	if (!t->plan) {
		fftw_free(t->buf);
		free(t);
		return -ENOMEM;
	}
	gw_tacho_opts_default(&to);
	to.rate_hz = o->rate_hz;
	to.ratio = o->ratio;
	to.timeout_s = 1;
	r = gw_tacho_new(&to, &t->angle);
	if (r < 0) {
		fftw_destroy_plan(t->plan);
		fftw_free(t->buf);
		free(t);
		return r;
	}
	t->ph = 1;
	t->ph2 = 1;
	t->step2 = 1;
	t->track = -1;
	t->rpm = NAN;
	t->snr_db = NAN;
	t->hint_rpm = NAN;
	t->hint_slope = NAN;
	t->rpm_now = NAN;
	t->off_since = NAN;
	*out = t;
	return 0;
}

void gw_tacholess_free(struct gw_tacholess *t)
{
	if (!t)
		return;
	gw_tacho_free(t->angle);
	fftw_destroy_plan(t->plan);
	fftw_free(t->buf);
	free(t);
}

/* re + i im exactly (CMPLX is not in every compiler's complex.h) */
static inline double complex cplx(double re, double im)
{
	double complex z;

	__real__ z = re;
	__imag__ z = im;
	return z;
}

/* C's complex product checks its result for NaN (Annex G); these operands are finite */
static inline double complex cmul(double complex a, double complex b)
{
	return cplx(creal(a) * creal(b) - cimag(a) * cimag(b),
		    creal(a) * cimag(b) + cimag(a) * creal(b));
}

static void set_nco(struct gw_tacholess *t, double f)
{
	if (!(f > 0) || f > 0.45 * t->fd * (double)t->D)
		f = t->f_nco;
	t->f_nco = f;
}

/* The k-th smallest of x[0..n) (x reordered): Hoare's selection, the value a sort would put
 * at k, without sorting the rest */
static double select_kth(double *x, size_t n, size_t k)
{
	size_t lo = 0, hi = n - 1;

	while (lo < hi) {
		const double pivot = x[lo + (hi - lo) / 2];
		size_t i = lo, j = hi;

		while (i <= j) {
			while (x[i] < pivot)
				i++;
			while (x[j] > pivot)
				j--;
			if (i <= j) {
				const double tmp = x[i];

				x[i] = x[j];
				x[j] = tmp;
				i++;
				if (j == 0)
					break;
				j--;
			}
		}
		if (k <= j)
			hi = j;
		else if (k >= i)
			lo = i;
		else
			break;
	}
	return x[k];
}

/* The power spectrum of the last NFFT baseband samples, bin k at k fd / NFFT (negative
 * frequencies above NFFT / 2). */
static void ridge_frame(struct gw_tacholess *t)
{
	for (size_t i = 0; i < NFFT; i++)
		t->buf[i] = t->z[(t->m - NFFT + i) & RMASK] * t->win[i];
	fftw_execute(t->plan);
	for (size_t i = 0; i < NFFT; i++) {
		const double re = creal(t->buf[i]), im = cimag(t->buf[i]);

		t->pow_[i] = re * re + im * im;
	}
}

static double bin_pow(const struct gw_tacholess *t, long k)
{
	return t->pow_[(size_t)(k & (NFFT - 1))];
}

/* The strongest bin within SEARCH_BINS of offset_hz: its frequency (parabolic on the log
 * power), power and its power over the median of +- NOISE_HZ. */
static double line_at(struct gw_tacholess *t, double offset_hz, double *f_hz, double *snr_db)
{
	const double df = t->fd / NFFT;
	const long c = lround(offset_hz / df), nb = lround(NOISE_HZ / df);
	long best = c;

	for (long k = c - SEARCH_BINS; k <= c + SEARCH_BINS; k++)
		if (bin_pow(t, k) > bin_pow(t, best))
			best = k;
	const double pm = bin_pow(t, best - 1), p0 = bin_pow(t, best), pp = bin_pow(t, best + 1);
	double d = 0;

	if (pm > 0 && p0 > 0 && pp > 0) {
		const double a = log(pm), b = log(p0), g = log(pp), den = a - 2 * b + g;

		if (den < 0)
			d = 0.5 * (a - g) / den;
		if (d > 0.5 || d < -0.5)
			d = 0;
	}
	*f_hz = ((double)best + d) * df;
	size_t n = 0;

	for (long k = c - nb; k <= c + nb && n < NFFT; k++)
		t->scratch[n++] = bin_pow(t, k);
	const double med = select_kth(t->scratch, n, n / 2);

	*snr_db = med > 0 && p0 > 0 ? 10 * log10(p0 / med) : (p0 > 0 ? 99 : -99);
	return p0;
}

static void lose(struct gw_tacholess *t)
{
	t->glide = 0;
	t->off_since = NAN;
	t->rpm_now = NAN;
	if (t->st == LOCKED || t->st == LOCKING)
		gw_tacho_reset(t->angle);
	t->rpm = NAN;
	t->have_phi = false;
	t->have_f = false;
	t->out_n = 0;
	t->low_s = 0;
}

static void seek(struct gw_tacholess *t, double rpm)
{
	lose(t);
	t->st = SEEKING;
	t->seek_f_in = rpm / 60;
	t->seek_order = t->o.orders[t->track >= 0 ? t->track : 0];
	t->seek_count = 0;
	set_nco(t, t->seek_f_in * t->seek_order);
}

/* A full frame at the seeking oscillator: the strongest candidate, if it stands out. */
static void try_seed(struct gw_tacholess *t)
{
	double best_p = 0, best_f = 0, best_snr = -99, f_in = t->seek_f_in;
	const double base = t->seek_order * t->seek_f_in;   /* the oscillator's aim */
	int best = -1;

	ridge_frame(t);
	if (t->seek_tol > 0) {
		/* a speed known only roughly: the input speed whose candidate lines, all at once,
		 * stand highest (the comb of their orders is told from its neighbours) */
		const double df = t->fd / NFFT;
		double top = -INFINITY, omax = 0;

		for (size_t c = 0; c < t->o.n_orders; c++)
			omax = fmax(omax, t->o.orders[c]);
		const double step = 0.2 * df / omax, lo = f_in * (1 - t->seek_tol);
		const long n = lround(2 * t->seek_tol * f_in / step);

		for (long i = 0; i <= n; i++) {
			const double fi = lo + (double)i * step;
			double score = 0;

			for (size_t c = 0; c < t->o.n_orders; c++) {
				const double x = (t->o.orders[c] * fi - base) / df;
				const long k = (long)floor(x);

				score += log(fmax(bin_pow(t, k), bin_pow(t, k + 1)) + 1e-300);
			}
			if (score > top) {
				top = score;
				f_in = fi;
			}
		}
	}
	for (size_t c = 0; c < t->o.n_orders; c++) {
		double f, snr;
		const double p = line_at(t, t->o.orders[c] * f_in - base, &f, &snr);

		if (snr >= SNR_LOCK_DB && p > best_p) {
			best = (int)c;
			best_p = p;
			best_f = f;
			best_snr = snr;
		}
	}
	t->snr_db = best >= 0 ? best_snr : NAN;
	t->seek_count = 0;
	if (best < 0)
		return;
	t->track = best;
	set_nco(t, t->f_nco + best_f);
	t->hint_ratio = t->f_nco / (t->o.orders[best] * t->seek_f_in);
	t->seek_tol = 0;
	t->st = LOCKING;
	t->aim_m = t->m;
	t->lock_wait = 3 * t->L;     /* the moving averages hold the old aim until flushed */
}

static void ridge_check(struct gw_tacholess *t)
{
	double f, snr;

	ridge_frame(t);
	line_at(t, 0, &f, &snr);
	/* the quality smoothed over a few frames: noise alone gives single frames of 5 dB */
	t->snr_db = isfinite(t->snr_db) ? t->snr_db + 0.3 * (snr - t->snr_db) : snr;
	if (t->snr_db < SNR_LOST_DB)
		t->low_s += HOP / t->fd;
	else
		t->low_s = 0;
	if (t->low_s >= LOST_S) {
		const double last = isfinite(t->rpm) ? t->rpm : t->seek_f_in * 60;

		seek(t, last);
	}
}

/* A phase output at index j = m - G: the line's phase there. */
static void on_phase(struct gw_tacholess *t, uint64_t j, double complex y)
{
	const double a = carg(y);

	if (!t->have_phi) {
		t->phi = a;
		t->have_phi = true;
	} else {
		double d = a - remainder(t->phi, 2 * M_PI);

		d = remainder(d, 2 * M_PI);
		t->phi += d;
	}
	const double Phi = t->psi_c[j & RMASK] + t->phi / (2 * M_PI);

	t->Phi[t->out_n & RMASK] = Phi;
	t->out_n++;
	if (t->out_n % KNOT_EVERY)
		return;
	const double order = t->o.orders[t->track], t_s = ((double)(j * t->D) +
							   0.5 * (double)(t->D - 1)) / t->fs;

	gw_tacho_push_angle(t->angle, t_s, Phi / order);
	if (t->out_n <= t->Q)
		return;
	const double f = (Phi - t->Phi[(t->out_n - 1 - t->Q) & RMASK]) * t->fd / (double)t->Q;

	if (t->have_f) {
		const double dt = KNOT_EVERY / t->fd, s = (f - t->f_prev) / dt;
		/* the rate of change smoothed over about half a second */
		t->slope += (s - t->slope) * (dt / 0.5 < 1 ? dt / 0.5 : 1);
	}
	t->f_prev = f;
	t->have_f = true;
	t->f_meas = f;
	t->rpm = 60 * f / order;
	if (t->rpm < t->o.min_rpm) {
		lose(t);
		t->st = IDLE;
		return;
	}
	/* aim at now: f is the mean over Q ending at j, G samples back. The oscillator glides
	 * there (its frequency a ramp, never a step): a kink in its phase would bend the
	 * averaged phase and feed back into the next aim. */
	double slope = t->slope;

	if (fabs(slope) > 0.5 * f)
		slope = copysign(0.5 * f, slope);
	const double target = f + slope * ((double)t->G + 0.5 * (double)t->Q) / t->fd;

	t->rpm_now = 60 * target / order;

	t->glide = slope + (target - t->f_nco) / GLIDE_S;
}

static void stage2(struct gw_tacholess *t, double complex u)
{
	const size_t L = t->L, i = t->ma_in % L;

	for (int s = 0; s < 3; s++) {
		const double complex old = t->ma[s][i];   /* 0 until the ring is full */

		t->ma[s][i] = u;
		t->sum[s] += u - old;
		if (i == L - 1) {
			/* re-add exactly once a turn: no drift of the running sum */
			double complex e = 0;

			for (size_t k = 0; k < L; k++)
				e += t->ma[s][k];
			t->sum[s] = e;
		}
		u = t->sum[s] / (double)L;
	}
	t->ma_in++;
	if (t->ma_in < 3 * (L - 1) + 1)
		return;
	if (t->st == LOCKING) {
		if (t->lock_wait && --t->lock_wait)
			return;
		t->st = LOCKED;
		/* the oscillator's first rate: the hint's, while there is one */
		t->slope = isfinite(t->hint_slope) && t->hint_t > (double)t->n / t->fs - 1
				   ? t->hint_slope / 60 * t->o.orders[t->track] * t->hint_ratio
				   : 0;
		t->glide = t->slope;
		t->have_phi = false;
		t->out_n = 0;
		t->low_s = 0;
	}
	if (t->st == LOCKED)
		on_phase(t, t->m - 1 - t->G, u);
}

static void decimated(struct gw_tacholess *t, double complex zval)
{
	const uint64_t j = t->m;

	t->z[j & RMASK] = zval;
	t->psi_c[j & RMASK] = t->psi0 + t->f_nco * 0.5 * (double)(t->D - 1) / t->fs;
	t->m++;
	t->psi0 += t->f_nco * (double)t->D / t->fs;
	if (t->st == LOCKED && t->glide != 0)
		set_nco(t, t->f_nco + t->glide / t->fd);
	stage2(t, zval);
	if (t->st == SEEKING && ++t->seek_count >= NFFT)
		try_seed(t);
	if (++t->since_fft >= HOP) {
		t->since_fft = 0;
		/* a frame that is all at the locked aim */
		if (t->st == LOCKED && t->m >= t->aim_m + NFFT)
			ridge_check(t);
	}
	/* the oscillator for the next decimated sample, exact from its phase */
	const double frac = t->psi0 - floor(t->psi0);

	const double complex step = cexp(-2 * M_PI * I * t->f_nco / t->fs);

	t->ph = cexp(-2 * M_PI * I * frac);
	t->ph2 = cmul(t->ph, step);
	t->step2 = cmul(step, step);
}

/* (re, im) in the lanes of a 16-byte vector; the lanes swapped */
typedef double v2df __attribute__((vector_size(16)));
#ifdef __clang__
#define SWAP2(a) __builtin_shufflevector(a, a, 1, 0)
#else
typedef int64_t v2di_idx __attribute__((vector_size(16)));
#define SWAP2(a) __builtin_shuffle(a, (v2di_idx){ 1, 0 })
#endif

void gw_tacholess_push(struct gw_tacholess *t, const float *x, size_t n, size_t stride)
{
	/* the sums and the oscillators in registers, multiplied out in vector arithmetic: C's
	 * complex product checks every result for NaN (Annex G), and through t every sample
	 * would wait on a store and a load. Two chains (the even and the odd samples of the
	 * decimated sample) so that each sample waits on the product of the one two back, not
	 * on its neighbour's: the phasor's product and the sum are a chain of dependent
	 * multiply-adds that bound this loop's speed. The chains follow the position in the
	 * decimated sample, not in the push, so that the sums do not depend on the pushes. */
	v2df acc = { creal(t->acc), cimag(t->acc) }, acc2 = { creal(t->acc2), cimag(t->acc2) };
	v2df ph = { creal(t->ph), cimag(t->ph) }, ph2 = { creal(t->ph2), cimag(t->ph2) };
	v2df s_re = { creal(t->step2), creal(t->step2) };
	v2df s_im = { -cimag(t->step2), cimag(t->step2) };
	size_t acc_n = t->acc_n;

	for (size_t i = 0; i < n;) {
		/* up to the decimated sample's end: loops without a branch */
		const size_t run = n - i < t->D - acc_n ? n - i : t->D - acc_n;
		const float *restrict p = x + i * stride;
		size_t k = 0;

		if (acc_n & 1) {
			acc2 += (double)p[0] * ph2;
			ph2 = ph2 * s_re + SWAP2(ph2) * s_im;
			k = 1;
		}
		for (; k + 2 <= run; k += 2) {
			const double v0 = p[k * stride], v1 = p[(k + 1) * stride];

			acc += v0 * ph;
			acc2 += v1 * ph2;
			ph = ph * s_re + SWAP2(ph) * s_im;
			ph2 = ph2 * s_re + SWAP2(ph2) * s_im;
		}
		if (k < run) {
			acc += (double)p[k * stride] * ph;
			ph = ph * s_re + SWAP2(ph) * s_im;
		}
		i += run;
		acc_n += run;
		if (acc_n == t->D) {
			const v2df sum = acc + acc2;
			const double complex zval = cplx(sum[0], sum[1]) / (double)t->D;

			acc = acc2 = (v2df){ 0, 0 };
			acc_n = 0;
			t->acc_n = 0;
			decimated(t, zval);
			ph = (v2df){ creal(t->ph), cimag(t->ph) };
			ph2 = (v2df){ creal(t->ph2), cimag(t->ph2) };
			s_re = (v2df){ creal(t->step2), creal(t->step2) };
			s_im = (v2df){ -cimag(t->step2), cimag(t->step2) };
		}
	}
	t->acc = cplx(acc[0], acc[1]);
	t->acc2 = cplx(acc2[0], acc2[1]);
	t->ph = cplx(ph[0], ph[1]);
	t->ph2 = cplx(ph2[0], ph2[1]);
	t->acc_n = acc_n;
	t->n += n;
}

void gw_tacholess_hint(struct gw_tacholess *t, double rpm)
{
	const double now = (double)t->n / t->fs;

	if (!(rpm >= t->o.min_rpm)) {
		t->hint_rpm = NAN;
		return;
	}
	if (isfinite(t->hint_rpm) && now - t->hint_t > 0.05) {
		const double s = (rpm - t->hint_rpm) / (now - t->hint_t);

		t->hint_slope = isfinite(t->hint_slope) ? t->hint_slope + 0.3 * (s - t->hint_slope) : s;
	} else if (!isfinite(t->hint_rpm)) {
		t->hint_slope = NAN;
	}
	if (!isfinite(t->hint_rpm) || now - t->hint_t > 0.05) {
		t->hint_rpm = rpm;
		t->hint_t = now;
	}
	switch (t->st) {
	case IDLE:
		seek(t, rpm);
		break;
	case SEEKING:
		/* follow the hint while the frame fills, so that the lines stay put in it */
		t->seek_f_in = rpm / 60;
		set_nco(t, t->seek_f_in * t->seek_order);
		break;
	case LOCKING:
		/* keep the chosen line at baseband while the averages fill */
		set_nco(t, rpm / 60 * t->o.orders[t->track] * t->hint_ratio);
		break;
	case LOCKED:
		/* off for HINT_S on end: one of them is wrong, and a hint is usually right */
		if (isfinite(t->rpm_now) && fabs(t->rpm_now - rpm) > HINT_TOL * rpm) {
			if (isnan(t->off_since))
				t->off_since = now;
			if (now - t->off_since >= HINT_S)
				seek(t, rpm);
		} else {
			t->off_since = NAN;
		}
		break;
	}
}

void gw_tacholess_seed(struct gw_tacholess *t, double rpm, double tol)
{
	if (!(rpm >= t->o.min_rpm) || t->st == LOCKED || t->st == LOCKING)
		return;
	seek(t, rpm);
	t->seek_tol = tol > 0 && tol < 0.2 ? tol : 0;
}

void gw_tacholess_reset(struct gw_tacholess *t)
{
	const double last = isfinite(t->rpm) ? t->rpm : t->seek_f_in * 60;

	lose(t);
	gw_tacho_reset(t->angle);
	memset(t->sum, 0, sizeof t->sum);
	memset(t->ma, 0, sizeof t->ma);
	t->ma_in = 0;
	t->seek_count = 0;
	if (t->st != IDLE && last >= t->o.min_rpm)
		seek(t, last);
}

bool gw_tacholess_locked(const struct gw_tacholess *t)
{
	return t->st == LOCKED && isfinite(t->rpm);
}

double gw_tacholess_rpm(const struct gw_tacholess *t)
{
	return gw_tacholess_locked(t) ? t->rpm : NAN;
}

double gw_tacholess_snr_db(const struct gw_tacholess *t)
{
	return t->snr_db;
}

double gw_tacholess_order(const struct gw_tacholess *t)
{
	return t->track >= 0 ? t->o.orders[t->track] : NAN;
}

struct gw_tacho *gw_tacholess_tacho(struct gw_tacholess *t)
{
	return t->angle;
}
