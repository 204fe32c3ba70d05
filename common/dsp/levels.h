/* Levels every interval: the fast companion of the block analysis (analysis.h), which needs
 * block_carrier_revs carrier revolutions (16 s at 890 rpm) per result.
 *
 * Frames of interleaved volts go in (gw_levels_push) with the stream index of the first one;
 * every interval_frames = round(interval_s * rate) frames of STREAM time one gw_levels_result
 * comes out through on_result, synchronously, from inside the push. Interval k covers the
 * stream frames [k N, (k + 1) N): the boundaries are counted in frames from the stream's
 * frame 0, so a replay as fast as possible gives the same intervals as a live run, however
 * the stream is cut into pushes (the result is the same to the bit). An interval that held no
 * frame (inside a gap) gives no result; one that a gap cut short says so in frames.
 *
 * Per accelerometer and interval (volts to m/s^2 with sensitivity_mv_per_g, 1 g = 9.80665
 * m/s^2), over the time samples of the interval and with the definitions of the block
 * features (metrics.h gw_metrics_time_stats): rms and peak about zero, crest = peak / rms,
 * kurtosis the normalised fourth central moment (1.5 for a sine, 3 for Gaussian noise),
 * from sums over four lanes ((stream frame mod 8) / 2), single precision within each run
 * of 64 frames aligned to multiples of 64 in stream frames and double across the runs, so
 * that the result does not depend on the pushes (on a spall recording rms, crest and
 * kurtosis within 4e-8 relative of sums all in double, the peak exact); and
 * velocity_rms, ISO 20816 broadband 10-1000 Hz, in mm/s. The band needs no 51.2 kHz: the
 * acceleration is first decimated by D = 2^n to the band rate rate / D, the lowest at or
 * above 5 kHz (D = 8 at 51.2, 48 and 44.1 kHz, 4 at 25.6 kHz, 1 below 10 kHz), through n
 * causal half-band low-pass decimators (output j = sum_k h[k] in[2j + 1 - k], single
 * precision): the last with the 23 taps of cot.h's cascade, the one before it the maximally
 * flat (3, 0, -25, 0, 150, 256, 150, 0, -25, 0, 3) / 512, any before that (-1, 0, 9, 16, 9,
 * 0, -1) / 32; together flat within 0.025 dB to 0.31 of the band rate (so to 1.5 kHz at
 * least), 0.001 dB to 1 kHz, an image that lands in 0..1 kHz 80 dB down or more (87 at
 * 51.2 kHz); decimated sample j is complete at stream frame D (j + 1) - 1 and counts in the
 * interval that holds that frame. At the band rate it goes through an
 * 8th-order Butterworth high-pass at 10 Hz and an 8th-order Butterworth low-pass at 1000 Hz
 * (bilinear, prewarped: -3 dB at the band edges, flat within 2 % from 12.5 to 800 Hz,
 * 48 dB/octave beyond, close to the block analysis' spectral band), then the symmetric
 * 3-tap FIR (-1/12, 7/6, -1/12) that corrects the trapezoidal integrator's gain (x / tan x,
 * x = pi f / band rate: at 790 and 1000 Hz 5 and 8 % low at 6.4 kHz uncorrected, 0.5 and
 * 1.4 % corrected; 1 and 2.4 % at 5.5 kHz)
 * and the trapezoidal integrator, and the RMS of that velocity is taken over the interval's
 * decimated samples. The filters run on across intervals (an interval of any length sees
 * settled filters); they start from rest at the first frame and after a gap, so the half
 * second after either carries the high-pass's settling.
 *
 * Speed: the tacho channel through a tracker of its own (tacho.h: the same trigger, stray
 * pulses dropped, missing ones filled), converted to the input shaft with the gearbox ratio.
 * rpm is the mean speed between two accepted pulses about an interval apart, the later one
 * the latest before the interval's end (a pulse is accepted once the next one confirms it,
 * so this lags the end by one to two pulse periods); the tracker forgets a lock after two
 * periods at stopped_rpm without a pulse. NaN before it has locked (four pulses).
 *
 * Operating state (gw_opstate), from the rpm of the last M = max(2, round(state_dwell_s /
 * interval_s)) intervals, the current one included:
 *   stopped    rpm < stopped_rpm, or no pulse for longer than a period at stopped_rpm
 *   unknown    rpm unknown otherwise, or fewer than M consecutive intervals with an rpm
 *   steady     max - min of the M rpm values <= steady_band_pct % of their mean
 *   runup      least-squares slope of rpm over time >= ramp_rpm_per_s
 *   coastdown  slope <= -ramp_rpm_per_s
 *   varying    anything else
 *
 * gw_levels_new allocates everything; gw_levels_push never allocates. */
#ifndef GW_DSP_LEVELS_H
#define GW_DSP_LEVELS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"
#include "dsp/rig.h"

/* [analysis] levels_interval_s, stopped_rpm, steady_band_pct, state_dwell_s, ramp_rpm_per_s
 * (conf/config.h embeds it in struct gw_analysis_cfg). */
struct gw_levels_cfg {
	double interval_s;        /* stream seconds per result */
	double stopped_rpm;       /* input shaft */
	double steady_band_pct;   /* of the mean rpm over state_dwell_s */
	double state_dwell_s;     /* how much rpm history the state is decided on */
	double ramp_rpm_per_s;    /* input shaft */
};

/* interval 1 s, stopped below 60 rpm, steady within 2 % over 3 s, ramps from 20 rpm/s */
void gw_levels_cfg_default(struct gw_levels_cfg *c);

/* What the keys must satisfy between them (each key's range is the table's): the dwell at
 * least two intervals. 0, or -EINVAL with ck naming the keys. */
int gw_levels_cfg_check(const struct gw_levels_cfg *c, struct gw_check *ck);

enum gw_opstate { GW_OPSTATE_UNKNOWN, GW_OPSTATE_STOPPED, GW_OPSTATE_STEADY,
		  GW_OPSTATE_RUNUP, GW_OPSTATE_COASTDOWN, GW_OPSTATE_VARYING, GW_OPSTATE_COUNT };

/* "unknown", "stopped", "steady", "runup", "coastdown", "varying"; "?" for anything else */
const char *gw_opstate_name(enum gw_opstate s);

/* The classifier alone, for tests and for anyone with an rpm series: history for M intervals
 * (the header's rule), allocated by gw_opstate_new. */
struct gw_opstate_tracker;
int gw_opstate_new(const struct gw_levels_cfg *c, struct gw_opstate_tracker **out);
void gw_opstate_free(struct gw_opstate_tracker *t);
/* One interval ending at t_s: its rpm (NaN unknown) and whether no pulse came for longer
 * than a period at stopped_rpm. Returns the state after it. */
enum gw_opstate gw_opstate_update(struct gw_opstate_tracker *t, double t_s, double rpm,
				  bool no_pulse);
/* Forget the history (a data gap). */
void gw_opstate_reset(struct gw_opstate_tracker *t);

#define GW_LEVELS_PER_SENSOR 5
#define GW_LEVEL_NAME_MAX 64

struct gw_levels_sensor {
	const char *name;         /* the sensor's */
	double rms, peak, crest, kurtosis;  /* m/s^2, m/s^2, 1, 1 */
	double velocity_rms_mm_s;
};

/* One value by name: "<sensor>.rms", ".peak", ".crest", ".kurtosis", ".velocity_rms". */
struct gw_level_value {
	char name[GW_LEVEL_NAME_MAX];
	double value;
	const char *unit;         /* "m/s^2", "mm/s", "" */
};

struct gw_levels_result {
	uint64_t index;           /* interval k: frames [k N, (k + 1) N) */
	double t_end_s;           /* (k + 1) N / rate */
	double interval_s;        /* N / rate */
	uint64_t frames;          /* frames the interval held: N unless a gap or the start cut it */
	double rpm;               /* input shaft, NaN unknown */
	enum gw_opstate state;
	size_t n_sensors;
	const struct gw_levels_sensor *sensor;
	size_t n_values;          /* n_sensors * GW_LEVELS_PER_SENSOR */
	const struct gw_level_value *values;
};

typedef void (*gw_levels_fn)(const struct gw_levels_result *r, void *user);

struct gw_levels;

/* rig: sensors and tacho (NULL tacho: rpm always unknown); what is kept of it is copied.
 * -EINVAL for no sensor, a bad rate or configuration (an interval under 2 frames), -ENOMEM. */
int gw_levels_new(const struct gw_rig *rig, double rate_hz, const struct gw_levels_cfg *cfg,
		  gw_levels_fn on_result, void *user, struct gw_levels **out);
void gw_levels_free(struct gw_levels *l);

/* frames rows of n_channels volts, the first at stream frame first_frame. A first_frame past
 * the end of the last push is a gap (as is gw_levels_gap); one before it starts a new stream
 * (a source that counts from 0 again): the partial interval is dropped. -EINVAL when
 * n_channels does not cover the configured channels. */
int gw_levels_push(struct gw_levels *l, uint64_t first_frame, const float *x, size_t frames,
		   size_t n_channels);

/* Samples were lost before the next push: the filters, the pulse trigger and the state's
 * history restart. */
void gw_levels_gap(struct gw_levels *l);

/* While on, the intervals' rpm is rpm (NaN: unknown) instead of the tacho's, and no pulse
 * does not mean stopped: the caller knows the tacho is dead and where the speed comes from
 * instead (analysis.h, the vibration). */
void gw_levels_speed_override(struct gw_levels *l, bool on, double rpm);

/* The frames per interval and the last result's rpm and state (NaN and unknown before). */
uint64_t gw_levels_interval_frames(const struct gw_levels *l);
double gw_levels_rpm(const struct gw_levels *l);
enum gw_opstate gw_levels_state(const struct gw_levels *l);

#endif
