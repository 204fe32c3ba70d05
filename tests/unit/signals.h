/* Analytic test signals for the DSP tests: a planetary rig (Zs 16, Zr 65, 3 planets, ring
 * held, sun in) whose input speed ramps linearly, a tacho on the input shaft and
 * accelerometer lines at exact carrier orders. Not a test itself (no test_ prefix). */
#ifndef GW_TEST_SIGNALS_H
#define GW_TEST_SIGNALS_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "conf/config.h"

#define SIG_CARRIER_PER_INPUT (16.0 / 81.0)
#define SIG_MV_PER_G 100.0
#define SIG_MAX_LINES 8

struct sig_line {
	double carrier_order, amp_ms2, phase;
	double am_order, am_depth;      /* amplitude modulation (1 + d cos(2 pi o theta_c)) */
};

struct sig {
	double fs, rpm0, rpm1, dur_s;   /* input shaft rpm ramps rpm0 -> rpm1 over dur_s */
	int ppr;
	struct sig_line line[SIG_MAX_LINES];
	int n_lines;
	double noise_ms2;               /* white Gaussian noise RMS */
	int tacho_on_carrier;           /* tacho pulses per carrier revolution instead */
	uint64_t seed;
};

/* input shaft revolutions at t */
static inline double sig_theta_in(const struct sig *s, double t)
{
	double acc = (s->rpm1 - s->rpm0) / s->dur_s;

	return (s->rpm0 * t + 0.5 * acc * t * t) / 60.0;
}

static inline double sig_rpm(const struct sig *s, double t)
{
	return s->rpm0 + (s->rpm1 - s->rpm0) * t / s->dur_s;
}

static inline double sig_gauss(uint64_t *st)
{
	/* xorshift64* + Box-Muller: reproducible everywhere */
	double u[2];

	for (int i = 0; i < 2; i++) {
		*st ^= *st >> 12;
		*st ^= *st << 25;
		*st ^= *st >> 27;
		u[i] = ((double)((*st * 2685821657736338717ull) >> 11) + 0.5) / 9007199254740992.0;
	}
	return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

static inline double sig_uniform(uint64_t *st)
{
	*st ^= *st >> 12;
	*st ^= *st << 25;
	*st ^= *st >> 27;
	return ((double)((*st * 2685821657736338717ull) >> 11) + 0.5) / 9007199254740992.0;
}

/* A tacho edge of finite slope: 0 V / 5 V, crossing 2.5 V upwards where ppr * theta is an
 * integer. */
static inline double sig_tacho_v(double theta_in, int ppr)
{
	double v = 3 * sin(2 * M_PI * ppr * theta_in);

	return 2.5 + 2.5 * (v > 1 ? 1 : v < -1 ? -1 : v);
}

/* Accelerometer in m/s^2 at t. */
static inline double sig_accel(const struct sig *s, double t, uint64_t *st)
{
	double tc = sig_theta_in(s, t) * SIG_CARRIER_PER_INPUT, a = 0;

	for (int i = 0; i < s->n_lines; i++) {
		const struct sig_line *l = &s->line[i];
		double env = 1 + l->am_depth * cos(2 * M_PI * l->am_order * tc);

		a += l->amp_ms2 * env * sin(2 * M_PI * l->carrier_order * tc + l->phase);
	}
	if (s->noise_ms2 > 0)
		a += s->noise_ms2 * sig_gauss(st);
	return a;
}

static inline float sig_volts(double a_ms2)
{
	return (float)(a_ms2 * SIG_MV_PER_G / 1000.0 / 9.80665);
}

/* Frames [accel volts, tacho volts], malloc'd; *n = frames. */
static inline float *sig_render(const struct sig *s, size_t *n)
{
	size_t frames = (size_t)(s->dur_s * s->fs);

	*n = 0;
	float *x = malloc(frames * 2 * sizeof(float));
	uint64_t st = s->seed ? s->seed : 88172645463325252ull;

	if (!x)
		return NULL;
	for (size_t i = 0; i < frames; i++) {
		double t = (double)i / s->fs;

		x[2 * i] = sig_volts(sig_accel(s, t, &st));
		x[2 * i + 1] = (float)sig_tacho_v(sig_theta_in(s, t) *
						  (s->tacho_on_carrier ? SIG_CARRIER_PER_INPUT : 1),
						  s->ppr);
	}
	*n = frames;
	return x;
}

/* The rig config of these signals: accel on channel 0, tacho on 1. */
static inline void sig_config(struct gw_config *cfg, int ppr)
{
	gw_config_defaults(cfg);
	cfg->n_sensors = 1;
	snprintf(cfg->sensor[0].name, sizeof cfg->sensor[0].name, "ring_a");
	cfg->sensor[0].channel = 0;
	cfg->sensor[0].sensitivity_mv_per_g = SIG_MV_PER_G;
	cfg->has_tacho = true;
	cfg->tacho.channel = 1;
	cfg->tacho.pulses_per_rev = ppr;
	cfg->tacho.shaft = GW_SHAFT_INPUT;
}

#endif
