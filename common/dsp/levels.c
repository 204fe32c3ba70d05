#include "levels.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dsp/kinematics.h"
#include "dsp/metrics.h"
#include "dsp/tacho.h"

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

/* Direct form II transposed, in double: the 10 Hz poles sit within 1e-3 of z = 1 at 51.2 kHz */
struct biquad {
	double b0, b1, b2, a1, a2;
};

struct sensor {
	int channel;
	double scale;                     /* volts -> m/s^2 */
	struct gw_metrics_moments mom;    /* of the interval, m/s^2 */
	double z[N_SECTIONS][2];
	double a_prev, v;                 /* integrator: last acceleration, velocity m/s */
	double v2_sum;
};

struct gw_levels {
	double rate_hz;
	struct gw_levels_cfg cfg;
	uint64_t n_frames;                /* per interval */
	size_t n_sensors;
	struct sensor s[GW_MAX_SENSORS];
	struct biquad bq[N_SECTIONS];
	size_t n_sections;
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
		memset(l->s[i].z, 0, sizeof l->s[i].z);
		l->s[i].a_prev = 0;
		l->s[i].v = 0;
	}
}

static void start_interval(struct gw_levels *l, uint64_t k)
{
	l->cur = k;
	l->cur_frames = 0;
	for (size_t i = 0; i < l->n_sensors; i++) {
		gw_metrics_moments_init(&l->s[i].mom);
		l->s[i].v2_sum = 0;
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
	/* the Butterworth's pole pairs: Q_k = 1 / (2 cos((2k + 1) pi / (2 ORDER))) */
	for (int k = 0; k < ORDER / 2; k++)
		l->bq[l->n_sections++] = section(VEL_LO_HZ, rate_hz,
						 0.5 / cos((2 * k + 1) * M_PI / (2 * ORDER)), true);
	/* below 2.2 kHz of sampling rate the band ends at Nyquist, where the rate ends it: the
	 * low-pass sections pass the signal through unchanged (y = 1 in + 0, exactly), so that
	 * the filter always has N_SECTIONS, a number the compiler can unroll */
	for (int k = 0; k < ORDER / 2; k++)
		l->bq[l->n_sections++] =
			VEL_HI_HZ < 0.45 * rate_hz
				? section(VEL_HI_HZ, rate_hz, 0.5 / cos((2 * k + 1) * M_PI / (2 * ORDER)),
					  false)
				: (struct biquad){ .b0 = 1 };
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

/* n frames, all inside the current interval */
static void run(struct gw_levels *l, const float *x, size_t n, size_t nc)
{
	for (size_t i = 0; i < l->n_sensors; i++) {
		struct sensor *s = &l->s[i];
		const float *p = x + s->channel;
		const double half_t = 0.5 / l->rate_hz;
		double s1 = s->mom.sum, s2 = s->mom.sum2, s3 = s->mom.sum3, s4 = s->mom.sum4;
		double mx = s->mom.max_abs, v2 = s->v2_sum, a_prev = s->a_prev, vel = s->v;
		/* the state and coefficients in locals: through s and l the compiler must assume
		 * they alias, and every sample then waits on a store and a load per section */
		struct biquad bq[N_SECTIONS];
		double z[N_SECTIONS][2];

		memcpy(bq, l->bq, sizeof bq);
		memcpy(z, s->z, sizeof z);
		for (size_t j = 0; j < n; j++) {
			const double a = (double)p[j * nc] * s->scale, a2 = a * a;
			double y = a;

			s1 += a;
			s2 += a2;
			s3 += a2 * a;
			s4 += a2 * a2;
			if (fabs(a) > mx)
				mx = fabs(a);
			for (size_t k = 0; k < N_SECTIONS; k++) {
				const double in = y;

				y = bq[k].b0 * in + z[k][0];
				z[k][0] = bq[k].b1 * in - bq[k].a1 * y + z[k][1];
				z[k][1] = bq[k].b2 * in - bq[k].a2 * y;
			}
			vel += half_t * (y + a_prev);
			a_prev = y;
			v2 += vel * vel;
		}
		memcpy(s->z, z, sizeof z);
		s->mom.n += (double)n;
		s->mom.sum = s1;
		s->mom.sum2 = s2;
		s->mom.sum3 = s3;
		s->mom.sum4 = s4;
		s->mom.max_abs = mx;
		s->v2_sum = v2;
		s->a_prev = a_prev;
		s->v = vel;
	}
	if (l->tacho) {
		gw_tacho_push(l->tacho, x + l->tacho_channel, n, nc);
		l->tacho_pushed += n;
	}
	l->cur_frames += n;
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

		gw_metrics_time_stats(&s->mom, &ts);
		o->rms = ts.rms;
		o->peak = ts.peak;
		o->crest = ts.crest;
		o->kurtosis = ts.kurtosis;
		o->velocity_rms_mm_s = s->mom.n > 0 ? 1000 * sqrt(s->v2_sum / s->mom.n) : 0;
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

		run(l, x, take, n_channels);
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
