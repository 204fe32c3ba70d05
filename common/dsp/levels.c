#include "levels.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dsp/cot.h"
#include "dsp/kinematics.h"
#include "dsp/metrics.h"
#include "dsp/tacho.h"

#ifdef __SSE__
#include <xmmintrin.h>
#endif

#define G_MS2 9.80665
#define VEL_LO_HZ 10.0
#define VEL_HI_HZ 1000.0
#define ORDER 8                 /* of each Butterworth, high-pass and low-pass */
#define N_SECTIONS ORDER        /* ORDER / 2 biquads each */

static const char *const opstate_names[GW_OPSTATE_COUNT] = {
	"unknown", "stopped", "steady", "runup", "coastdown", "varying"
};

const char *gw_opstate_name(enum gw_opstate s)
{
	return (unsigned)s < GW_OPSTATE_COUNT ? opstate_names[s] : "?";
}

void gw_levels_cfg_default(struct gw_levels_cfg *c)
{
	c->interval_s = 1;
	c->stopped_rpm = 60;
	c->steady_band_pct = 2;
	c->state_dwell_s = 3;
	c->ramp_rpm_per_s = 20;
}

int gw_levels_cfg_check(const struct gw_levels_cfg *c, struct gw_check *ck)
{
	static const char *const keys[] = { "state_dwell_s", "levels_interval_s", NULL };

	if (c->state_dwell_s < 2 * c->interval_s - 1e-9)
		return gw_check_fail(ck, keys, "state_dwell_s %g must be at least two "
				     "levels_interval_s (%g s): the state is decided on the rpm of "
				     "several intervals", c->state_dwell_s, c->interval_s);
	return 0;
}

/* --- the operating-state classifier ------------------------------------------------------ */

struct gw_opstate_tracker {
	struct gw_levels_cfg cfg;
	size_t m;                 /* intervals the state is decided on */
	size_t n, head;           /* consecutive known values held, next slot */
	double *t, *rpm;
};

static size_t dwell_intervals(const struct gw_levels_cfg *c)
{
	const double m = round(c->state_dwell_s / c->interval_s);

	return m < 2 ? 2 : (size_t)m;
}

int gw_opstate_new(const struct gw_levels_cfg *c, struct gw_opstate_tracker **out)
{
	struct gw_opstate_tracker *t;

	if (!(c->interval_s > 0) || !(c->state_dwell_s > 0) || !(c->state_dwell_s / c->interval_s < 1e6))
		return -EINVAL;
	t = calloc(1, sizeof *t);
	if (!t)
		return -ENOMEM;
	t->cfg = *c;
	t->m = dwell_intervals(c);
	t->t = calloc(t->m, sizeof *t->t);
	t->rpm = calloc(t->m, sizeof *t->rpm);
	if (!t->t || !t->rpm) {
		gw_opstate_free(t);
		return -ENOMEM;
	}
	*out = t;
	return 0;
}

void gw_opstate_free(struct gw_opstate_tracker *t)
{
	if (!t)
		return;
	free(t->t);
	free(t->rpm);
	free(t);
}

void gw_opstate_reset(struct gw_opstate_tracker *t)
{
	t->n = 0;
	t->head = 0;
}

enum gw_opstate gw_opstate_update(struct gw_opstate_tracker *t, double t_s, double rpm,
				  bool no_pulse)
{
	const struct gw_levels_cfg *c = &t->cfg;

	if (isfinite(rpm)) {
		t->t[t->head] = t_s;
		t->rpm[t->head] = rpm;
		t->head = (t->head + 1) % t->m;
		if (t->n < t->m)
			t->n++;
	} else {
		t->n = 0;
	}
	if (no_pulse || (isfinite(rpm) && rpm < c->stopped_rpm))
		return GW_OPSTATE_STOPPED;
	if (!isfinite(rpm) || t->n < t->m)
		return GW_OPSTATE_UNKNOWN;
	/* over the last m values: the band, then the least-squares slope (times relative to the
	 * newest, so that hours of stream time cost no precision) */
	double lo = INFINITY, hi = -INFINITY, sum = 0, st = 0, stt = 0, sr = 0, str = 0;

	for (size_t i = 0; i < t->m; i++) {
		const double x = t->t[i] - t_s, y = t->rpm[i];

		lo = y < lo ? y : lo;
		hi = y > hi ? y : hi;
		sum += y;
		st += x;
		stt += x * x;
		sr += y;
		str += x * y;
	}
	const double n = (double)t->m, mean = sum / n, den = n * stt - st * st;
	const double slope = den > 0 ? (n * str - st * sr) / den : 0;

	if (hi - lo <= c->steady_band_pct / 100 * mean)
		return GW_OPSTATE_STEADY;
	if (slope >= c->ramp_rpm_per_s)
		return GW_OPSTATE_RUNUP;
	if (slope <= -c->ramp_rpm_per_s)
		return GW_OPSTATE_COASTDOWN;
	return GW_OPSTATE_VARYING;
}

/* --- the levels -------------------------------------------------------------------------- */

/* Direct form II transposed, in double: the 10 Hz poles sit close to z = 1 even at the
 * decimated rate */
struct biquad {
	double b0, b1, b2, a1, a2;
};

/* The velocity band runs at rate / D (D = 2^n_stages, the decimated rate 5 kHz or more):
 * n_stages half-band low-pass decimators by 2 in single precision, the last the causal
 * 23-tap Kaiser-windowed sinc of the order tracking's cascade (cot.h: flat within 0.002 dB to
 * 0.155 of its input rate, > 70 dB down from 0.345), those before it shorter (below). Output
 * j of a stage is sum_k h[k] in[2j + 1 - k], k = 0..2 h: the stages keep their last inputs,
 * so decimated sample j of the band is complete at stream frame D (j + 1) - 1, whatever the
 * pushes. */
#define HB_H GW_COT_HALFBAND_H  /* half-length: h[11] the centre, h[11 +- odd] the others */
#define MAX_STAGES 4
/* The stages before the last: maximally flat half-bands (as many of the response's
 * derivatives zero at 0 and at Nyquist as the taps allow), (-1, 0, 9, 16, 9, 0, -1) / 32 and
 * (3, 0, -25, 0, 150, 256, 150, 0, -25, 0, 3) / 512, as the centre and the odd taps from it;
 * exact in float. Their input rates are 8 (or more) and 4 times the band rate, so the band's
 * top (0.31 of the band rate) is 0.039 and 0.078 of it, where they are 0.006 and 0.016 dB low,
 * and what they let through near their Nyquist lands in the last stage's stopband or past
 * the low-pass' corner: an image in 0..1 kHz is as far down as with the 23 taps at every
 * stage (80 dB or more, the last stage's), at a third and a half of the multiplications. */
static const float hb_flat7[4] = { 0.5f, 9.0f / 32, 0, -1.0f / 32 };
static const float hb_flat11[6] = { 0.5f, 150.0f / 512, 0, -25.0f / 512, 0, 3.0f / 512 };
#define MIN_BAND_RATE 5000.0    /* decimate while rate / 2^(n+1) stays at or above this */
#define SLICE 1024              /* frames per pass of run() */
#define BAND_RUN 128            /* band samples per pass of each filter section */

/* A stage's inputs split by the parity of their index: e[k] = in[2 (base + k)], o[k] =
 * in[2 (base + k) + 1], so that its outputs are vector arithmetic with no shuffle; the first
 * stage's as the deinterleaving leaves them (the index is the stream frame), the others' as
 * the stage before writes them; end: the index after the last input. */
#define EO_CAP (SLICE / 2 + HB_H + 8)
struct eo_stage {
	float e[EO_CAP], o[EO_CAP];
	int64_t base, end, next;          /* next: the next output's index */
	bool fresh;
	int h;
	const float *taps;
};

/* The moments of the interval in four lanes, lane = (stream frame mod 8) / 2, each summed in
 * stream order: vectorisable, and the same to the bit however the stream is cut. Within a
 * run of MOM_RUN frames aligned to multiples of MOM_RUN in stream frames the sums are single
 * precision (t1..t4: four float lanes a vector where two double lanes were, 16 terms a
 * lane), at the run's end (and the interval's) they are folded into the double sums
 * s1..s4: the boundaries are the stream's, so the pushes still change nothing (x^4 leaves
 * float's normal range only under 3e-10 V, far below any converter's step). Volts; the
 * scale to m/s^2 is applied at the interval's end. hi, lo: the largest and the smallest
 * sample of each lane (and 0), so that the peak is max(hi, -lo); a NaN sample is never
 * either, as in a scalar comparison (the block's peak, metrics.c). */
#define MOM_RUN 64
typedef double v2df __attribute__((vector_size(16)));
typedef float v4sf __attribute__((vector_size(16)));
typedef int32_t v4si __attribute__((vector_size(16)));

/* a > b ? a : b and a < b ? a : b lane by lane: one instruction each where SSE has them
 * (gcc does not find them in the masks) */
static inline v4sf v4sf_max(v4sf a, v4sf b)
{
#ifdef __SSE__
	return _mm_max_ps(a, b);
#else
	const v4si gt = a > b;

	return (v4sf)(((v4si)a & gt) | ((v4si)b & ~gt));
#endif
}

static inline v4sf v4sf_min(v4sf a, v4sf b)
{
#ifdef __SSE__
	return _mm_min_ps(a, b);
#else
	const v4si lt = a < b;

	return (v4sf)(((v4si)a & lt) | ((v4si)b & ~lt));
#endif
}

/* Lanes i, j, k, l of the 8 of a and b (a's first) */
#ifdef __clang__
#define GW_SHUFFLE4(a, b, i, j, k, l) __builtin_shufflevector(a, b, i, j, k, l)
#else
#define GW_SHUFFLE4(a, b, i, j, k, l) __builtin_shuffle(a, b, (v4si){ i, j, k, l })
#endif

struct lanes {
	double s1[4], s2[4], s3[4], s4[4];
	v4sf t1, t2, t3, t4;              /* of the run so far */
	v4sf hi, lo;
	double n;
};

static void lanes_fold(struct lanes *m, v4sf t1, v4sf t2, v4sf t3, v4sf t4)
{
	for (int k = 0; k < 4; k++) {
		m->s1[k] += (double)t1[k];
		m->s2[k] += (double)t2[k];
		m->s3[k] += (double)t3[k];
		m->s4[k] += (double)t4[k];
	}
}

struct sensor {
	int channel;
	double scale;                     /* volts -> m/s^2 */
	struct lanes mom;                 /* of the interval, volts */
	struct eo_stage st[MAX_STAGES];   /* the half-band stages */
	float band[SLICE / 2 + 8];        /* the last stage's outputs of a slice */
	double z[N_SECTIONS][2];
	double y1, y2;                    /* the band's last two outputs (the integrator's
					   * correction) */
	double c_prev, v;                 /* integrator: last corrected input, velocity */
	double v2_sum, v_n;               /* over the interval's decimated samples */
};

struct gw_levels {
	double rate_hz;
	struct gw_levels_cfg cfg;
	uint64_t n_frames;                /* per interval */
	size_t n_sensors;
	struct sensor s[GW_MAX_SENSORS];
	struct biquad bq[N_SECTIONS];     /* the high-pass sections, then the low-pass */
	size_t n_sections;
	bool lowpass;                     /* the low-pass sections run (a band rate over
					   * 2.2 kHz) */
	double gain;                      /* the product of the running sections' b0 */
	int n_stages;                     /* half-band decimators before the band filters */
	double band_rate;                 /* rate_hz / 2^n_stages */
	float hb[HB_H + 1];               /* h[11 + i] = h[11 - i]: hb[0] centre, hb[odd i] */
	int tacho_channel, max_channel;
	/* the speed: the tacho's own validation (tacho.h: strays and missing pulses), on the
	 * tacho channel alone; its time counts the samples pushed into it, which a gap does not
	 * rewind, so tacho time = (stream frame + tacho_off) / rate */
	struct gw_tacho *tacho;
	uint64_t tacho_pushed;
	int64_t tacho_off;
	double rpm_per_rps;               /* input rpm per tacho-shaft revolution per second */
	double stop_period;               /* frames: a pulse period at stopped_rpm */
	uint64_t since;                   /* stream frame the tacho (re)started at */
	/* the current interval */
	bool started, gap;
	uint64_t next_frame;              /* stream frame after the last pushed */
	uint64_t cur, cur_frames;         /* interval index and frames it holds */
	struct gw_opstate_tracker *state;
	gw_levels_fn on_result;
	void *user;
	double rpm;
	bool speed_override;              /* gw_levels_speed_override */
	double override_rpm;
	enum gw_opstate last_state;
	struct gw_levels_sensor out[GW_MAX_SENSORS];
	struct gw_level_value values[GW_MAX_SENSORS * GW_LEVELS_PER_SENSOR];
};

/* RBJ's cookbook biquads: the bilinear transform of the analog sections with the frequency
 * prewarped, which is what scipy.signal.butter gives too */
static struct biquad section(double f0, double rate_hz, double q, bool highpass)
{
	const double k = tan(M_PI * f0 / rate_hz), norm = 1 / (1 + k / q + k * k);
	struct biquad b;

	b.b0 = highpass ? norm : k * k * norm;
	b.b1 = highpass ? -2 * b.b0 : 2 * b.b0;
	b.b2 = b.b0;
	b.a1 = 2 * (k * k - 1) * norm;
	b.a2 = (1 - k / q + k * k) * norm;
	return b;
}

static void restart_filters(struct gw_levels *l)
{
	for (size_t i = 0; i < l->n_sensors; i++) {
		struct sensor *s = &l->s[i];

		memset(s->z, 0, sizeof s->z);
		for (int k = 0; k < MAX_STAGES; k++)
			s->st[k].fresh = true;
		s->y1 = s->y2 = s->c_prev = s->v = 0;
	}
}

static void start_interval(struct gw_levels *l, uint64_t k)
{
	l->cur = k;
	l->cur_frames = 0;
	for (size_t i = 0; i < l->n_sensors; i++) {
		memset(&l->s[i].mom, 0, sizeof l->s[i].mom);
		l->s[i].v2_sum = 0;
		l->s[i].v_n = 0;
	}
}

static const char *const what[GW_LEVELS_PER_SENSOR] = {
	"rms", "peak", "crest", "kurtosis", "velocity_rms"
};
static const char *const unit[GW_LEVELS_PER_SENSOR] = { "m/s^2", "m/s^2", "", "", "mm/s" };

int gw_levels_new(const struct gw_rig *rig, double rate_hz, const struct gw_levels_cfg *cfg,
		  gw_levels_fn on_result, void *user, struct gw_levels **out)
{
	struct gw_levels *l;
	int r;

	if (!rig->n_sensors || rig->n_sensors > GW_MAX_SENSORS || !(rate_hz > 0) ||
	    !(cfg->interval_s * rate_hz >= 2) || !(cfg->interval_s * rate_hz < 1e15) ||
	    !(cfg->stopped_rpm > 0) || !on_result)
		return -EINVAL;
	l = calloc(1, sizeof *l);
	if (!l)
		return -ENOMEM;
	r = gw_opstate_new(cfg, &l->state);
	if (r < 0) {
		free(l);
		return r;
	}
	l->rate_hz = rate_hz;
	l->cfg = *cfg;
	l->n_frames = (uint64_t)llround(cfg->interval_s * rate_hz);
	l->on_result = on_result;
	l->user = user;
	l->max_channel = -1;
	l->n_sensors = rig->n_sensors;
	for (size_t i = 0; i < rig->n_sensors; i++) {
		const struct gw_sensor_cfg *sc = &rig->sensor[i];
		struct sensor *s = &l->s[i];

		s->channel = sc->channel;
		s->scale = G_MS2 * 1000.0 / sc->sensitivity_mv_per_g;
		if (sc->channel > l->max_channel)
			l->max_channel = sc->channel;
		l->out[i].name = rig->sensor[i].name;
		for (int k = 0; k < GW_LEVELS_PER_SENSOR; k++) {
			struct gw_level_value *v = &l->values[i * GW_LEVELS_PER_SENSOR + (size_t)k];

			snprintf(v->name, sizeof v->name, "%.31s.%s", sc->name, what[k]);
			v->unit = unit[k];
			v->value = NAN;
		}
	}
	/* the decimation: as many halvings as keep the band's rate at MIN_BAND_RATE or more */
	l->band_rate = rate_hz;
	while (l->n_stages < MAX_STAGES && l->band_rate / 2 >= MIN_BAND_RATE) {
		l->n_stages++;
		l->band_rate /= 2;
	}
	gw_cot_halfband(l->hb);
	/* the last stage the cascade's half-band; the one before it, and those before that,
	 * the maximally flat half-bands of 11 and 7 taps, which the wide gap between the band
	 * (to 0.31 of the band rate) and its first image asks no more of */
	for (size_t i = 0; i < l->n_sensors; i++)
		for (int k = 0; k < l->n_stages; k++) {
			struct eo_stage *st = &l->s[i].st[k];
			const int left = l->n_stages - 1 - k;

			st->h = left == 0 ? HB_H : left == 1 ? 5 : 3;
			st->taps = left == 0 ? l->hb : left == 1 ? hb_flat11 : hb_flat7;
		}
	/* the Butterworth's pole pairs: Q_k = 1 / (2 cos((2k + 1) pi / (2 ORDER))) */
	for (int k = 0; k < ORDER / 2; k++)
		l->bq[l->n_sections++] = section(VEL_LO_HZ, l->band_rate,
						 0.5 / cos((2 * k + 1) * M_PI / (2 * ORDER)), true);
	/* below 2.2 kHz of sampling rate the band ends at Nyquist, where the rate ends it: the
	 * low-pass sections do not run (and would pass the signal through unchanged) */
	l->lowpass = VEL_HI_HZ < 0.45 * l->band_rate;
	for (int k = 0; k < ORDER / 2; k++)
		l->bq[l->n_sections++] =
			l->lowpass ? section(VEL_HI_HZ, l->band_rate,
					     0.5 / cos((2 * k + 1) * M_PI / (2 * ORDER)), false)
				   : (struct biquad){ .b0 = 1 };
	/* the sections run with their numerators divided by b0 (1, -+2, 1), the gains
	 * multiplied into the input's scale */
	l->gain = 1;
	for (size_t k = 0; k < l->n_sections; k++)
		l->gain *= l->bq[k].b0;
	l->tacho_channel = -1;
	l->rpm = NAN;
	if (rig->tacho) {
		struct gw_kinematics kin;
		double tacho_per_input = 1;

		if (rig->tacho->shaft == GW_SHAFT_CARRIER) {
			if (!rig->gearbox || gw_kin_compute(rig->gearbox, 1.0, &kin) < 0 ||
			    !(fabs(kin.carrier_hz) > 0)) {
				gw_levels_free(l);
				return -EINVAL;
			}
			tacho_per_input = fabs(kin.carrier_hz);
		}
		if (rig->tacho->pulses_per_rev < 1) {
			gw_levels_free(l);
			return -EINVAL;
		}
		l->tacho_channel = rig->tacho->channel;
		if (l->tacho_channel > l->max_channel)
			l->max_channel = l->tacho_channel;
		l->rpm_per_rps = 60.0 / tacho_per_input;
		l->stop_period = rate_hz * l->rpm_per_rps / rig->tacho->pulses_per_rev /
				 cfg->stopped_rpm;

		struct gw_tacho_opts to;

		gw_tacho_opts_default(&to);
		to.rate_hz = rate_hz;
		to.threshold_v = rig->tacho->threshold_v;
		to.hysteresis_v = rig->tacho->hysteresis_v;
		to.pulses_per_rev = rig->tacho->pulses_per_rev;
		to.ratio = 1;
		/* slower than stopped_rpm is stopped: a lock then is forgotten */
		to.timeout_s = 2 * l->stop_period / rate_hz;
		r = gw_tacho_new(&to, &l->tacho);
		if (r < 0) {
			gw_levels_free(l);
			return r;
		}
	}
	*out = l;
	return 0;
}

void gw_levels_free(struct gw_levels *l)
{
	if (!l)
		return;
	gw_opstate_free(l->state);
	gw_tacho_free(l->tacho);
	free(l);
}

static void restart_tacho(struct gw_levels *l, uint64_t at)
{
	if (!l->tacho)
		return;
	gw_tacho_reset(l->tacho);
	l->tacho_off = (int64_t)l->tacho_pushed - (int64_t)at;
	l->since = at;
}

void gw_levels_gap(struct gw_levels *l)
{
	l->gap = true;
}

/* Deinterleave n samples (p[i nc], i < n, the first at stream frame f) into e and o by the
 * frame's parity (e[k - kb] = frame 2 k, o[k - kb] = frame 2 k + 1) and add them to the
 * moments' lanes, all in one pass over the rows: groups of eight frames aligned to multiples
 * of 8, lane k taking frames 2 k and 2 k + 1 of the group in that order (the even ones of a
 * group are added, then the odd ones), the frames outside the slice zero (which adds
 * nothing, so that a group cut between two pushes sums as a whole one); in single precision
 * over each run of MOM_RUN frames aligned to multiples of MOM_RUN, folded into the double
 * sums at the run's end. */
static void split_add(struct lanes *m, const float *restrict p, size_t nc, size_t n,
		      uint64_t f, float *restrict e, float *restrict o, int64_t kb)
{
	v4sf t1 = m->t1, t2 = m->t2, t3 = m->t3, t4 = m->t4;
	v4sf hi = m->hi, lo = m->lo;
	size_t i = 0;

#define LANES_ADD(xs)                                                                 \
	do {                                                                            \
		const v4sf q_ = (xs) * (xs);                                            \
                                                                                        \
		t1 += (xs);                                                             \
		t2 += q_;                                                               \
		t3 += q_ * (xs);                                                        \
		t4 += q_ * q_;                                                          \
		hi = v4sf_max(xs, hi);                                                  \
		lo = v4sf_min(xs, lo);                                                  \
	} while (0)

	while (i < n) {
		const uint64_t fi = f + i;

		if (!(fi & 7) && n - i >= 8) {
			/* whole groups to the end of the run or of the slice */
			const size_t left = MOM_RUN - (size_t)(fi % MOM_RUN);
			const size_t ng = (n - i < left ? n - i : left) / 8;
			const size_t s1 = nc, s2 = 2 * nc, s3 = 3 * nc, s4 = 4 * nc, s5 = 5 * nc;
			const size_t s6 = 6 * nc, s7 = 7 * nc, s8 = 8 * nc;
			const float *restrict q = p + i * nc;
			const size_t k = (size_t)((int64_t)(fi >> 1) - kb);
			float *restrict ek = e + k, *restrict ok = o + k;

			for (size_t g = 0; g < ng; g++) {
				const v4sf ev = { q[0], q[s2], q[s4], q[s6] };
				const v4sf od = { q[s1], q[s3], q[s5], q[s7] };

				memcpy(ek, &ev, sizeof ev);
				memcpy(ok, &od, sizeof od);
				LANES_ADD(ev);
				LANES_ADD(od);
				q += s8;
				ek += 4;
				ok += 4;
			}
			i += 8 * ng;
		} else {
			/* a partial group */
			v4sf ev = { 0, 0, 0, 0 }, od = { 0, 0, 0, 0 };
			const uint64_t g = fi & ~(uint64_t)7;

			for (; i < n && f + i < g + 8; i++) {
				const uint64_t fr = f + i;
				const size_t k = (size_t)((int64_t)(fr >> 1) - kb), lane = (fr & 7) >> 1;
				const float v = p[i * nc];

				if (fr & 1) {
					o[k] = v;
					od[lane] = v;
				} else {
					e[k] = v;
					ev[lane] = v;
				}
			}
			LANES_ADD(ev);
			LANES_ADD(od);
		}
		if (!((f + i) % MOM_RUN)) {
			lanes_fold(m, t1, t2, t3, t4);
			t1 = t2 = t3 = t4 = (v4sf){ 0, 0, 0, 0 };
		}
	}
#undef LANES_ADD
	m->t1 = t1;
	m->t2 = t2;
	m->t3 = t3;
	m->t4 = t4;
	m->hi = hi;
	m->lo = lo;
	m->n += (double)n;
}

/* The interval's moments in m/s^2: the run so far folded in, the lanes summed in order. */
static void lanes_moments(const struct lanes *l, double scale, struct gw_metrics_moments *m)
{
	struct lanes d = *l;
	double s[4] = { 0, 0, 0, 0 };
	float peak = 0;

	lanes_fold(&d, d.t1, d.t2, d.t3, d.t4);
	for (int k = 0; k < 4; k++) {
		s[0] += d.s1[k];
		s[1] += d.s2[k];
		s[2] += d.s3[k];
		s[3] += d.s4[k];
		peak = d.hi[k] > peak ? d.hi[k] : peak;
		peak = -d.lo[k] > peak ? -d.lo[k] : peak;
	}
	m->n = l->n;
	m->sum = s[0] * scale;
	m->sum2 = s[1] * scale * scale;
	m->sum3 = s[2] * scale * scale * scale;
	m->sum4 = s[3] * (scale * scale) * (scale * scale);
	m->max_abs = (double)peak * scale;
}

/* Four outputs of a half-band: hb[0] c[0..3] + the sums over odd i of hb[i] (w[(h - i) / 2 +
 * 0..3] + w[(h + i) / 2 + 0..3]), c the centre taps' inputs, w the window's oldest of the
 * others */
static inline __attribute__((always_inline)) v4sf
hb_acc(const float *c, const float *w, const int h, const float *hb)
{
	v4sf acc, a, b;

	memcpy(&a, c, sizeof a);
	acc = hb[0] * a;
#pragma GCC unroll 6
	for (int i = 1; i <= h; i += 2) {
		memcpy(&a, w + (h - i) / 2, sizeof a);
		memcpy(&b, w + (h + i) / 2, sizeof b);
		acc += hb[i] * (a + b);
	}
	return acc;
}

/* A stage from its input's index f0 on, zeros before it: its first output is the first whose
 * window ends at or after f0. */
static void eo_restart(struct eo_stage *st, int64_t f0)
{
	st->next = f0 / 2;
	st->base = st->next - st->h;
	st->end = f0;
	memset(st->e, 0, ((size_t)st->h + 1) * sizeof(float));
	memset(st->o, 0, ((size_t)st->h + 1) * sizeof(float));
	st->fresh = false;
}

/* A stage's outputs from what its inputs allow: output j is taps[0] e[j - (h - 1) / 2] + the
 * sum over odd i of taps[i] (o[j - (h + i) / 2] + o[j - (h - i) / 2]) (indices from base),
 * complete once o[j] is in; into out in order (the last stage), or split by parity into the
 * next stage's inputs. */
static inline __attribute__((always_inline)) size_t
eo_run_h(struct eo_stage *st, const int h, float *restrict out, struct eo_stage *nx)
{
	const float *hb = st->taps;
	const int64_t last = st->end / 2 - 1;     /* the last output whose o[j] is in */

	if (last < st->next)
		return 0;
	const size_t nq = (size_t)(last - st->next + 1);
	const size_t q0 = (size_t)(st->next - st->base);
	const int64_t j0 = st->next;
	/* the lanes past nq read what the arrays hold there (finite: earlier inputs or zeros)
	 * and are dropped */
	const float *restrict e = st->e + q0, *restrict o = st->o + q0;
	size_t q = 0;

	if (!nx) {
		for (; q + 4 <= nq; q += 4) {
			const v4sf acc = hb_acc(e + q - (h - 1) / 2, o + q - h, h, hb);

			memcpy(out + q, &acc, sizeof acc);
		}
	} else {
		if (nx->fresh)
			eo_restart(nx, j0);
		/* eight outputs at a time: those of even offset from j0 go to one array, the
		 * others to the other (which is which j0's parity says) */
		const bool odd = j0 & 1;
		float *restrict ne = nx->e + ((j0 + odd) / 2 - nx->base);
		float *restrict no = nx->o + ((j0 - odd) / 2 - nx->base);
		float *restrict pf = odd ? no : ne, *restrict ps = odd ? ne : no;

		for (; q + 8 <= nq; q += 8) {
			const v4sf a = hb_acc(e + q - (h - 1) / 2, o + q - h, h, hb);
			const v4sf b = hb_acc(e + q + 4 - (h - 1) / 2, o + q + 4 - h, h, hb);
			const v4sf first = GW_SHUFFLE4(a, b, 0, 2, 4, 6);
			const v4sf second = GW_SHUFFLE4(a, b, 1, 3, 5, 7);

			memcpy(pf + q / 2, &first, sizeof first);
			memcpy(ps + q / 2, &second, sizeof second);
		}
	}
	for (; q < nq; q += 4) {
		const v4sf acc = hb_acc(e + q - (h - 1) / 2, o + q - h, h, hb);

		for (size_t k = 0; k < 4 && q + k < nq; k++) {
			const int64_t j = j0 + (int64_t)(q + k);

			if (!nx)
				out[q + k] = acc[k];
			else if (j & 1)
				nx->o[j / 2 - nx->base] = acc[k];
			else
				nx->e[j / 2 - nx->base] = acc[k];
		}
	}
	if (nx)
		nx->end += (int64_t)nq;
	st->next += (int64_t)nq;
	/* keep from the oldest input the next output needs */
	const int64_t keep = st->next - h;
	const size_t drop = (size_t)(keep - st->base), cnt = (size_t)((st->end + 1) / 2 - keep);

	memmove(st->e, st->e + drop, cnt * sizeof(float));
	memmove(st->o, st->o + drop, cnt * sizeof(float));
	st->base = keep;
	return nq;
}

/* the stage's half-length a constant in each copy, so that the taps' loop unrolls */
static size_t eo_run(struct eo_stage *st, float *restrict out, struct eo_stage *nx)
{
	switch (st->h) {
	case 3:
		return eo_run_h(st, 3, out, nx);
	case 5:
		return eo_run_h(st, 5, out, nx);
	default:
		return eo_run_h(st, HB_H, out, nx);
	}
}

/* Four biquads in series over m samples of run, in place: direct form II transposed with
 * the numerator over b0, (1, 2 sign, 1) (sign -1 high-pass, 1 low-pass), the states z */
static inline __attribute__((always_inline)) void
sections4(v2df *restrict run, size_t m, v2df (*restrict z)[2], const v2df *restrict a1,
	  const v2df *restrict a2, double sign)
{
	v2df z00 = z[0][0], z01 = z[0][1], z10 = z[1][0], z11 = z[1][1];
	v2df z20 = z[2][0], z21 = z[2][1], z30 = z[3][0], z31 = z[3][1];

#define SECTION(k, s0, s1)                                                             \
	do {                                                                            \
		const v2df y_ = u + (s0);                                               \
                                                                                        \
		(s0) = (sign > 0 ? (s1) + (u + u) : (s1) - (u + u)) - a1[(k)] * y_;     \
		(s1) = u - a2[(k)] * y_;                                                \
		u = y_;                                                                 \
	} while (0)
	for (size_t j = 0; j < m; j++) {
		v2df u = run[j];

		SECTION(0, z00, z01);
		SECTION(1, z10, z11);
		SECTION(2, z20, z21);
		SECTION(3, z30, z31);
		run[j] = u;
	}
#undef SECTION
	z[0][0] = z00;
	z[0][1] = z01;
	z[1][0] = z10;
	z[1][1] = z11;
	z[2][0] = z20;
	z[2][1] = z21;
	z[3][0] = z30;
	z[3][1] = z31;
}

/* One section of sections4 on one number: the same arithmetic as a lane of it */
static inline __attribute__((always_inline)) double
section1(double u, double *z0, double *z1, double a1, double a2, double sign)
{
	const double y = u + *z0;

	*z0 = (sign > 0 ? *z1 + (u + u) : *z1 - (u + u)) - a1 * y;
	*z1 = u - a2 * y;
	return y;
}

/* The band filters of a sensor without a partner (the last of an odd count) where both
 * halves run: the high-pass sections in one lane, the low-pass ones in the other a sample
 * behind (the high-pass output of sample j - 1 goes through them while sample j goes through
 * the high-pass), so that the vector's two lanes both work; u * {-2, 2} is exactly -(u + u)
 * and u + u. Each sample sees the arithmetic of band_filters' lanes in the same order, to the
 * bit. */
static void band_lone(struct gw_levels *l, struct sensor *s, const float *restrict in,
		      size_t nb)
{
	const double half_t = 0.5 / l->band_rate, c0 = 7.0 / 6, c1 = -1.0 / 12;
	const double scale = s->scale * l->gain;
	const int H = ORDER / 2;             /* the low-pass' first section */
	double a1[N_SECTIONS], a2[N_SECTIONS];
	v2df va1[ORDER / 2], va2[ORDER / 2];
	const v2df sg = { -2, 2 };
	double y1 = s->y1, y2 = s->y2, c_prev = s->c_prev, vel = s->v, v2 = s->v2_sum;

	for (int k = 0; k < N_SECTIONS; k++) {
		a1[k] = l->bq[k].a1;
		a2[k] = l->bq[k].a2;
	}
	for (int k = 0; k < H; k++) {
		va1[k] = (v2df){ a1[k], a1[H + k] };
		va2[k] = (v2df){ a2[k], a2[H + k] };
	}
	for (size_t j0 = 0; j0 < nb; j0 += BAND_RUN) {
		const size_t m = nb - j0 < BAND_RUN ? nb - j0 : BAND_RUN;
		double run[BAND_RUN];
		double u = (double)in[j0] * scale;

		/* sample 0 through the high-pass alone */
		for (int k = 0; k < H; k++)
			u = section1(u, &s->z[k][0], &s->z[k][1], a1[k], a2[k], -1);
		v2df z00 = { s->z[0][0], s->z[H][0] }, z01 = { s->z[0][1], s->z[H][1] };
		v2df z10 = { s->z[1][0], s->z[H + 1][0] }, z11 = { s->z[1][1], s->z[H + 1][1] };
		v2df z20 = { s->z[2][0], s->z[H + 2][0] }, z21 = { s->z[2][1], s->z[H + 2][1] };
		v2df z30 = { s->z[3][0], s->z[H + 3][0] }, z31 = { s->z[3][1], s->z[H + 3][1] };

#define SECTION2(k, s0, s1)                                                            \
	do {                                                                            \
		const v2df y_ = w + (s0);                                               \
                                                                                        \
		(s0) = ((s1) + w * sg) - va1[(k)] * y_;                                 \
		(s1) = w - va2[(k)] * y_;                                               \
		w = y_;                                                                 \
	} while (0)
		for (size_t j = 1; j < m; j++) {
			v2df w = { (double)in[j0 + j] * scale, u };

			SECTION2(0, z00, z01);
			SECTION2(1, z10, z11);
			SECTION2(2, z20, z21);
			SECTION2(3, z30, z31);
			u = w[0];
			run[j - 1] = w[1];
		}
#undef SECTION2
		const v2df zz[ORDER / 2][2] = { { z00, z01 }, { z10, z11 }, { z20, z21 },
						{ z30, z31 } };

		for (int k = 0; k < H; k++)
			for (int c = 0; c < 2; c++) {
				s->z[k][c] = zz[k][c][0];
				s->z[H + k][c] = zz[k][c][1];
			}
		/* the last sample through the low-pass alone */
		for (int k = H; k < N_SECTIONS; k++)
			u = section1(u, &s->z[k][0], &s->z[k][1], a1[k], a2[k], 1);
		run[m - 1] = u;
		for (size_t j = 0; j < m; j++) {
			const double y = run[j], c = c1 * y + c0 * y1 + c1 * y2;

			y2 = y1;
			y1 = y;
			vel += half_t * (c + c_prev);
			c_prev = c;
			v2 += vel * vel;
		}
	}
	s->y1 = y1;
	s->y2 = y2;
	s->c_prev = c_prev;
	s->v = vel;
	s->v2_sum = v2;
	s->v_n += (double)nb;
}

/* The band filters of every sensor over its nb band samples, two sensors at a time in the
 * lanes of a 16-byte vector (the baseline's: the compiler keeps 32-byte ones on the stack):
 * one sensor's sections form a chain of dependent multiply-adds, which independent chains
 * fill (a lane past the last sensor repeats it and is dropped). Each lane computes what the
 * sensor alone would, to the bit. */
static void band_filters(struct gw_levels *l, const float *const *bands, size_t nb)
{
	/* the band filter's integrator: trapezoidal, its gain x / tan x (x = pi f / band rate)
	 * corrected by the symmetric 3-tap FIR -1/12, 7/6, -1/12 (1 + x^2 / 3 to second order):
	 * 0.5 % low at 790 Hz and 6.4 kHz instead of 5 % (levels.h) */
	const double half_t = 0.5 / l->band_rate, c0 = 7.0 / 6, c1 = -1.0 / 12;
	const size_t ns = l->n_sensors;
	/* the coefficients in locals: through l the compiler must assume they alias the
	 * state, and every sample then waits on a store and a load per section */
	v2df a1[N_SECTIONS], a2[N_SECTIONS];

	for (size_t k = 0; k < N_SECTIONS; k++) {
		a1[k] = (v2df){ l->bq[k].a1, l->bq[k].a1 };
		a2[k] = (v2df){ l->bq[k].a2, l->bq[k].a2 };
	}
	for (size_t g = 0; g < ns; g += 2) {
		if (g + 1 == ns && l->lowpass) {
			band_lone(l, &l->s[g], bands[g], nb);
			break;
		}
		struct sensor *sn[2];
		const float *restrict in[2];
		v2df z[N_SECTIONS][2];
		v2df y1 = { 0 }, y2 = { 0 }, c_prev = { 0 }, vel = { 0 }, v2 = { 0 }, scale = { 0 };

		for (size_t q = 0; q < 2; q++) {
			const size_t i = g + q < ns ? g + q : ns - 1;

			sn[q] = &l->s[i];
			in[q] = bands[i];
			for (size_t k = 0; k < N_SECTIONS; k++) {
				z[k][0][q] = sn[q]->z[k][0];
				z[k][1][q] = sn[q]->z[k][1];
			}
			y1[q] = sn[q]->y1;
			y2[q] = sn[q]->y2;
			c_prev[q] = sn[q]->c_prev;
			vel[q] = sn[q]->v;
			v2[q] = sn[q]->v2_sum;
			scale[q] = sn[q]->scale * l->gain;
		}
		/* four sections at a time over a run of samples: their states stay in
		 * registers, where the states of all eight (32 of the baseline's 16-byte
		 * registers) went to the stack and back every sample; the sections are in
		 * series, so every sample sees the same arithmetic in the same order */
		for (size_t j0 = 0; j0 < nb; j0 += BAND_RUN) {
			const size_t m = nb - j0 < BAND_RUN ? nb - j0 : BAND_RUN;
			v2df run[BAND_RUN];

			for (size_t j = 0; j < m; j++) {
				const v2df y = { in[0][j0 + j], in[1][j0 + j] };

				run[j] = y * scale;
			}
			sections4(run, m, z, a1, a2, -1);
			if (l->lowpass)
				sections4(run, m, z + ORDER / 2, a1 + ORDER / 2, a2 + ORDER / 2, 1);
			for (size_t j = 0; j < m; j++) {
				const v2df y = run[j], c = c1 * y + c0 * y1 + c1 * y2;

				y2 = y1;
				y1 = y;
				vel += half_t * (c + c_prev);
				c_prev = c;
				v2 += vel * vel;
			}
		}
		for (size_t q = 0; q < 2 && g + q < ns; q++) {
			struct sensor *s = sn[q];

			for (size_t k = 0; k < N_SECTIONS; k++) {
				s->z[k][0] = z[k][0][q];
				s->z[k][1] = z[k][1][q];
			}
			s->y1 = y1[q];
			s->y2 = y2[q];
			s->c_prev = c_prev[q];
			s->v = vel[q];
			s->v2_sum = v2[q];
			s->v_n += (double)nb;
		}
	}
}

static void run_slice(struct gw_levels *l, uint64_t f, const float *x, size_t n, size_t nc)
{
	const float *bands[GW_MAX_SENSORS];
	size_t n_band = 0;
	float scratch[SLICE];

	for (size_t i = 0; i < l->n_sensors; i++) {
		struct sensor *s = &l->s[i];
		const float *p = x + s->channel;
		const float *band;
		size_t nb = n;

		if (l->n_stages) {
			struct eo_stage *s0 = &s->st[0];

			if (s0->fresh)
				eo_restart(s0, (int64_t)f);
			split_add(&s->mom, p, nc, n, f, s0->e, s0->o, s0->base);
			s0->end += (int64_t)n;
			band = s->band;
			for (int k = 0; k < l->n_stages; k++) {
				const bool to_band = k + 1 == l->n_stages;

				nb = eo_run(&s->st[k], s->band, to_band ? NULL : &s->st[k + 1]);
				if (!nb)
					break;
			}
		} else {
			/* the band at the stream's rate: the samples in order, the split a
			 * scratch for the moments */
			float *in = scratch, e[SLICE / 2 + 2], o[SLICE / 2 + 2];

#pragma GCC unroll 4
			for (size_t j = 0; j < n; j++)
				in[j] = p[j * nc];
			split_add(&s->mom, p, nc, n, f, e, o, (int64_t)(f >> 1));
			band = in;
		}
		bands[i] = band;
		n_band = nb;
	}
	band_filters(l, bands, n_band);
	if (l->tacho) {
		gw_tacho_push(l->tacho, x + l->tacho_channel, n, nc);
		l->tacho_pushed += n;
	}
	l->cur_frames += n;
}

/* n frames from stream frame f, all inside the current interval */
static void run(struct gw_levels *l, uint64_t f, const float *x, size_t n, size_t nc)
{
	while (n) {
		const size_t take = n < SLICE ? n : SLICE;

		run_slice(l, f, x, take, nc);
		f += take;
		x += take * nc;
		n -= take;
	}
}

/* The mean speed between two accepted pulses about an interval apart, the later one the
 * latest before the interval's end (stream frame end): the angle at a pulse is exact and
 * known once the next pulse confirms it, so this lags the interval's end by one or two
 * pulse periods. NaN before the tacho has locked or while it has one pulse. */
static double interval_rpm(struct gw_levels *l, uint64_t end)
{
	const double len = (double)l->n_frames / l->rate_hz;
	const double t_end = (double)((int64_t)end + l->tacho_off) / l->rate_hz;
	double tb, thb, ta, tha;
	uint64_t k = 0;

	while (gw_tacho_knot(l->tacho, k, &tb, &thb) == 0 && tb > t_end)
		k++;
	if (gw_tacho_knot(l->tacho, k, &tb, &thb) < 0 || gw_tacho_knot(l->tacho, ++k, &ta, &tha) < 0)
		return NAN;
	/* back to the pulse an interval before (or the oldest kept since the lock) */
	for (double t, th; tb - ta < len && gw_tacho_knot(l->tacho, k + 1, &t, &th) == 0; k++) {
		ta = t;
		tha = th;
	}
	return l->rpm_per_rps * (thb - tha) / (tb - ta);
}

static void finish_interval(struct gw_levels *l)
{
	const uint64_t end = (l->cur + 1) * l->n_frames;
	struct gw_levels_result r = {
		.index = l->cur, .t_end_s = (double)end / l->rate_hz,
		.interval_s = (double)l->n_frames / l->rate_hz, .frames = l->cur_frames,
		.n_sensors = l->n_sensors, .sensor = l->out,
		.n_values = l->n_sensors * GW_LEVELS_PER_SENSOR, .values = l->values,
	};
	bool no_pulse = false;

	for (size_t i = 0; i < l->n_sensors; i++) {
		const struct sensor *s = &l->s[i];
		struct gw_levels_sensor *o = &l->out[i];
		struct gw_level_value *v = &l->values[i * GW_LEVELS_PER_SENSOR];
		struct gw_time_stats ts;

		struct gw_metrics_moments mom;

		lanes_moments(&s->mom, s->scale, &mom);
		gw_metrics_time_stats(&mom, &ts);
		o->rms = ts.rms;
		o->peak = ts.peak;
		o->crest = ts.crest;
		o->kurtosis = ts.kurtosis;
		o->velocity_rms_mm_s = s->v_n > 0 ? 1000 * sqrt(s->v2_sum / s->v_n) : 0;
		v[0].value = o->rms;
		v[1].value = o->peak;
		v[2].value = o->crest;
		v[3].value = o->kurtosis;
		v[4].value = o->velocity_rms_mm_s;
	}
	r.rpm = NAN;
	if (l->speed_override) {
		/* the tacho is dead: the analysis' speed (the vibration's, or unknown) */
		r.rpm = l->override_rpm;
	} else if (l->tacho) {
		r.rpm = interval_rpm(l, end);
		const double last = gw_tacho_last_pulse(l->tacho);
		const double quiet = isfinite(last)
			? (double)((int64_t)end + l->tacho_off) - last * l->rate_hz
			: (double)(end - l->since);

		no_pulse = quiet > l->stop_period;
	}
	r.state = gw_opstate_update(l->state, r.t_end_s, r.rpm, no_pulse);
	l->rpm = r.rpm;
	l->last_state = r.state;
	l->on_result(&r, l->user);
}

int gw_levels_push(struct gw_levels *l, uint64_t first_frame, const float *x, size_t frames,
		   size_t n_channels)
{
	const uint64_t n = l->n_frames;

	if ((long)n_channels <= l->max_channel)
		return -EINVAL;
	if (!frames)
		return 0;
	if (!l->started || l->gap || first_frame != l->next_frame) {
		const bool back = first_frame < l->next_frame;

		/* an interval a gap cut short ends when the stream has passed its end */
		if (l->started && !back && l->cur_frames && first_frame >= (l->cur + 1) * n)
			finish_interval(l);
		if (!l->started || back || first_frame >= (l->cur + 1) * n)
			start_interval(l, first_frame / n);
		restart_filters(l);
		restart_tacho(l, first_frame);
		if (l->started)
			gw_opstate_reset(l->state);
		l->started = true;
		l->gap = false;
	}
	uint64_t f = first_frame;

	while (frames) {
		const uint64_t end = (l->cur + 1) * n;
		const size_t take = end - f < frames ? (size_t)(end - f) : frames;

		run(l, f, x, take, n_channels);
		x += take * n_channels;
		f += take;
		frames -= take;
		if (f == end) {
			finish_interval(l);
			start_interval(l, l->cur + 1);
		}
	}
	l->next_frame = f;
	return 0;
}

uint64_t gw_levels_interval_frames(const struct gw_levels *l)
{
	return l->n_frames;
}

void gw_levels_speed_override(struct gw_levels *l, bool on, double rpm)
{
	l->speed_override = on;
	l->override_rpm = rpm;
}

double gw_levels_rpm(const struct gw_levels *l)
{
	return l->rpm;
}

enum gw_opstate gw_levels_state(const struct gw_levels *l)
{
	return l->last_state;
}
