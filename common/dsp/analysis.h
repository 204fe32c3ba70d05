/* The streaming analysis shared by gearwatchd and `gearwatch analyze`.
 *
 * Frames of interleaved volts go in (gw_analysis_push); the tacho channel (or external pulse
 * times / encoder angles) gives the shaft angle; every accelerometer is order-tracked to
 * samples_per_rev samples per revolution of the reference shaft; every block_carrier_revs
 * carrier revolutions (every block_hop_carrier_revs when set or auto: overlapping blocks, each the
 * last block_carrier_revs) one gw_analysis_result comes out through opts.on_result, synchronously,
 * from inside gw_analysis_push (the result and everything it points to are valid only during
 * the callback). Accelerometer volts become m/s^2 with the config's sensitivity_mv_per_g
 * (1 g = 9.80665 m/s^2).
 *
 * Per block and accelerometer: time statistics (over the time samples the block's angle span
 * covers), ISO 20816 velocity RMS 10-1000 Hz (from Hann-windowed 16384-sample frames,
 * acceleration spectrum / (2 pi f)), the averaged frequency spectrum, the order spectrum of the
 * block (Hann, one frame of the whole block: resolution 1 / block revolutions) with its
 * strongest lines, mesh harmonics, sideband families (metrics.h: read leakage-free from the
 * block's rectangular-window spectrum where the lines fall on bins), the envelope order
 * spectrum at the fault orders, the carrier TSA and its gear metrics.
 * Every result also carries a flat list of named features ("<sensor>.<feature>" and a few
 * global ones, listed in gearwatch-messages(7) under features), for publishing and thresholds.
 *
 * Block-size invariant: the results do not depend on how the stream is cut into pushes.
 * gw_analysis_push never allocates; it may call on_result any number of times.
 * A data gap (gw_analysis_gap) restarts tracking: the partial block is dropped and counted.
 *
 * Speed source. The first accelerometer also goes through a vibration tracker
 * (dsp/tacholess.h) on the planet-pass lines next to the mesh (carrier orders k N_planets
 * within N_planets of Zr, and Zr), hinted with the tacho's speed while the tacho is ok. The
 * order tracking follows the tacho while it is ok; once it has not been for half a second,
 * the vibration tracker's angle when it is locked (fallback = vibration) or nothing; back to
 * the tacho after a second of it ok. A switch restarts the order tracking (the partial block is
 * dropped), so a block's angle is all of one source (speed_source). */
#ifndef GW_ANALYSIS_H
#define GW_ANALYSIS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"
#include "dsp/levels.h"
#include "dsp/metrics.h"
#include "dsp/rig.h"
#include "dsp/tacho.h"
#include "dsp/tacholess.h"

struct gw_analysis_result;

/* One row of the order map: the spectrum of map_revs reference revolutions of the first
 * accelerometer at its mean input speed. */
struct gw_analysis_map_row {
	double t_start_s, t_end_s;
	double rpm;               /* input shaft, mean over the frame */
	size_t n_bins;
	double order_step;        /* reference orders per bin */
	const double *amp;        /* m/s^2 peak */
};

enum gw_tacho_source { GW_TACHO_ANALOG, GW_TACHO_EXTERNAL };

/* The automatic hop's longest: 16 carrier revolutions (5.5 s at 890 rpm input), so that the
 * shipped 48-revolution blocks come every third of a block: 9 decisions in a steady minute
 * at 890 rpm instead of 3, each at the full block's order resolution. */
#define GW_ANALYSIS_AUTO_HOP 16.0

/* Where the shaft angle of the order tracking comes from (speed_source in the messages). */
enum gw_speed_source { GW_SPEED_TACHO, GW_SPEED_VIBRATION, GW_SPEED_NONE };
const char *gw_speed_source_name(enum gw_speed_source s); /* "tacho", "vibration", "none" */

/* What to do when the tacho is dead: track the speed from the vibration, or nothing. */
enum gw_speed_fallback { GW_FALLBACK_VIBRATION, GW_FALLBACK_NONE };
extern const char *const gw_speed_fallback_names[];       /* "vibration", "none", NULL */

/* The tacho's health, every 1024-frame chunk: ok (locked, a pulse confirmed within the last
 * 4.5 periods, and over the last half second at least half the pulses received accepted),
 * flat (no pulse for a second), noise (pulses, but not locked or mostly rejected: chatter,
 * a broken wire picking up hum). */
enum gw_tacho_state { GW_TACHO_OK, GW_TACHO_FLAT, GW_TACHO_NOISE };
const char *gw_tacho_state_name(enum gw_tacho_state s);  /* "ok", "flat", "noise" */

/* The speed as the analysis sees it now (gw_analysis_speed). */
struct gw_analysis_speed {
	enum gw_speed_source source;
	enum gw_tacho_state tacho;
	double tacho_ok_s;        /* the last confirmed pulse while ok (stream s), NaN: never */
	double tacho_rpm;         /* input rpm between its last two accepted pulses, NaN */
	bool stopped;             /* flat tacho after a speed under 2 stopped_rpm and no line in
				   * the vibration: the machine stands, the tacho is not at fault */
	bool vibration_locked;
	double vibration_rpm;     /* the tracker's input rpm (tacholess.h), NaN */
	double vibration_snr_db;
	double rpm;               /* of the source in use, NaN with none */
};

/* [analysis] of the configuration (conf/config.h embeds it); 0 means "derive". */
struct gw_analysis_cfg {
	enum gw_shaft reference;      /* order-domain reference shaft */
	double block_carrier_revs;    /* carrier revolutions per analysis block */
	double block_hop_carrier_revs; /* a block every so many (0: auto, GW_ANALYSIS_AUTO_HOP) */
	double max_order;             /* highest analysed order of the reference (0: auto) */
	int samples_per_rev;          /* power of two (0: auto) */
	int mesh_harmonics;
	int sidebands;
	double history_s;
	enum gw_speed_fallback speed_fallback; /* a dead tacho: vibration (default) or none */
	bool sweep_blocks;            /* blocks within [diagnosis] bin_rpm during sweeps (true) */
	double sweep_min_carrier_revs; /* the shortest sweep block (8) */
	double nominal_rpm;           /* no tacho from the start: seed the vibration (0: none) */
	struct gw_levels_cfg levels;  /* the levels every interval, beside the blocks */
};

struct gw_analysis_opts {
	enum gw_shaft ref;          /* reference shaft of the order domain; default carrier */
	double block_carrier_revs;  /* carrier revolutions per analysis block; default 48 */
	double block_hop_carrier_revs; /* a block every so many carrier revolutions, each the
				     * last block_carrier_revs (a whole fraction of it, 1/1 to
				     * 1/16); 0: blocks end to end; < 0: auto, the fewest equal
				     * hops of at most GW_ANALYSIS_AUTO_HOP carrier revolutions
				     * (what [analysis] block_hop_carrier_revs = 0 gives) */
	double max_order;           /* highest analysed order of ref; 0: 200 carrier orders
				     * (3 mesh harmonics and sidebands) in ref orders */
	int samples_per_rev;        /* of ref, power of two; 0: smallest >= 2.5 max_order */
	int n_mesh_harmonics;       /* for families; default 3 (<= GW_MAX_MESH_HARMONICS) */
	int n_sidebands;            /* K each side; default 3 (<= GW_MAX_SIDEBANDS) */
	double map_revs;            /* order map frame in ref revolutions; 0: no map */
	enum gw_tacho_source tacho; /* analog: the config's tacho channel in the frames */
	double history_s;           /* input history (bounds the lowest speed); default 4 s */
	enum gw_speed_fallback fallback; /* when the tacho is dead; default vibration */
	bool vibration_only;        /* the tacho only seeds the vibration tracker: the order
				     * tracking follows the vibration from its lock on (to measure
				     * the fallback against the tacho on the same recording) */
	double nominal_rpm;         /* > 0: when the tacho has not been ok in the first second
				     * (absent), the vibration tracker is seeded with this input
				     * speed, known within 3 %; 0: the tacho's speed only */
	double stopped_rpm;         /* input; default 60 ([analysis] stopped_rpm) */
	double steady_band_pct;     /* a block's state (levels.h's rule): default 2 */
	double ramp_rpm_per_s;      /* default 20 */
	double state_dwell_s;       /* the sweep's detection, default 3 ([analysis] keys) */
	double sweep_bin_rpm;       /* > 0: during a sweep, blocks short enough to stay within
				     * this speed range (the callers give [diagnosis] bin_rpm);
				     * 0: no sweep blocks */
	double sweep_min_carrier_revs; /* the shortest sweep block, carrier revolutions (default
				     * 8: the shortest the signatures diagnose); a faster sweep
				     * gives blocks of this length over more than the bin */
	void (*on_result)(const struct gw_analysis_result *r, void *user);
	void (*on_map)(const struct gw_analysis_map_row *row, void *user);
	void *user;
};

/* What [analysis] must satisfy beyond each key's range: samples_per_rev 0 or a power of two
 * >= 8, max_order within 0.45 samples_per_rev, and the levels' gw_levels_cfg_check. 0, or
 * -EINVAL with ck naming the keys. */
int gw_analysis_cfg_check(const struct gw_analysis_cfg *c, struct gw_check *ck);

/* The defaults above, from [analysis] when given (c may be NULL). */
void gw_analysis_opts_default(struct gw_analysis_opts *o, const struct gw_analysis_cfg *c);

#define GW_ANALYSIS_TOP_LINES 10
#define GW_ANALYSIS_ENV_LINES 9     /* sun, planet, ring fault orders x harmonics 1..3 */
#define GW_FEATURE_NAME_MAX 64

struct gw_order_line {
	double order;               /* reference orders */
	double amp;                 /* m/s^2 peak */
};

struct gw_env_line {
	const char *what;           /* "sun", "planet" or "ring" */
	int harmonic;
	double order;               /* reference orders */
	double amp;                 /* m/s^2 peak of the envelope */
};

struct gw_accel_result {
	const char *name;           /* the sensor's name */
	int channel;
	struct gw_time_stats time;  /* m/s^2 */
	double velocity_rms_mm_s;   /* ISO 20816 broadband 10-1000 Hz */
	size_t n_freq_bins;
	double freq_step_hz;
	const double *freq_amp;     /* averaged amplitude spectrum, m/s^2 peak (power average) */
	size_t n_order_bins;
	const double *order_amp;    /* block order spectrum, m/s^2 peak, bin i = i * order_step */
	const double *order_amp_rect; /* the same, rectangular window (families, metrics.h) */
	size_t n_lines;
	struct gw_order_line line[GW_ANALYSIS_TOP_LINES]; /* strongest, above order 0.5 */
	double mesh_amp[GW_MAX_MESH_HARMONICS];           /* A(m Zr), m/s^2 */
	/* local mesh reference of the families: the strongest of m Zr + j, |j| <= N (metrics.h) */
	double mesh_ref_amp[GW_MAX_MESH_HARMONICS];       /* m/s^2 */
	double mesh_ref_order[GW_MAX_MESH_HARMONICS];     /* carrier orders */
	struct gw_sideband_family family[GW_FAMILY_COUNT];
	struct gw_env_line env[GW_ANALYSIS_ENV_LINES];
	bool has_tsa;               /* false when the block holds under 2 carrier revolutions */
	struct gw_gear_metrics gear;
	size_t tsa_len;             /* samples per carrier revolution */
	const double *tsa;          /* the carrier TSA, m/s^2 */
	const double *residual, *difference, *regular;
	/* McFadden planet separation (tsa.h), only with the carrier as reference and a carrier
	 * tacho of one pulse per revolution at the reference mark (the carrier's phase must be
	 * known): n_planets averages of planet_len samples per planet revolution, one after the
	 * other, and the sun's of sun_len per sun revolution. */
	bool has_planets;
	int n_planets;
	size_t planet_len, sun_len;
	const double *planet_avg, *sun_avg;
};

struct gw_feature {
	char name[GW_FEATURE_NAME_MAX];   /* "ring_a.fm4", "rpm_mean" */
	double value;
	const char *unit;                 /* "m/s^2", "mm/s", "dB", "rpm", "" */
};

struct gw_analysis_result {
	uint64_t block;             /* sequence number since gw_analysis_new */
	double t_start_s, t_end_s;  /* stream time of the block's first and last angle sample */
	double rpm_mean, rpm_min, rpm_max;  /* input shaft */
	enum gw_shaft ref;
	double ref_revs;            /* reference revolutions in the block */
	double carrier_revs;
	double order_step;          /* reference orders per bin of order_amp */
	struct gw_tacho_stats tacho;  /* cumulative */
	uint64_t gaps;              /* gw_analysis_gap calls, cumulative */
	uint64_t dropped_blocks;    /* partial blocks lost to gaps or tacho loss, cumulative */
	enum gw_speed_source speed_source; /* the block's angle: tacho or vibration */
	double rpm_per_s;           /* least-squares slope of the input speed over the block */
	enum gw_opstate state;      /* of the block's own speed (levels.h's rule, the block as
				     * the dwell) */
	size_t n_accel;
	const struct gw_accel_result *accel;
	size_t n_features;
	const struct gw_feature *features;
};

struct gw_analysis;

/* rig gives the gearbox, the sensors (channel, sensitivity) and the tacho (channel, pulses,
 * shaft, threshold); what the analysis keeps of it is copied. -EINVAL with no sensor, no
 * tacho (for analog tacho), a bad option; -ENOMEM. */
int gw_analysis_new(const struct gw_rig *rig, double rate_hz,
		    const struct gw_analysis_opts *opts, struct gw_analysis **out);
void gw_analysis_free(struct gw_analysis *a);

/* frames rows of n_channels volts. -EINVAL if n_channels does not cover the configured
 * channels. */
int gw_analysis_push(struct gw_analysis *a, const float *interleaved_volts, size_t frames,
		     size_t n_channels);

/* External tacho (opts.tacho = GW_TACHO_EXTERNAL): pulse times or encoder angle (tacho-shaft
 * revolutions) in stream seconds, i.e. frames pushed / rate. Push the pulses before the frames
 * they cover, or at least within history_s of them. */
void gw_analysis_push_pulses(struct gw_analysis *a, const double *times_s, size_t n);
void gw_analysis_push_angle(struct gw_analysis *a, double t_s, double revs);

/* A data gap before the next frames: tracking restarts, the partial block is dropped. */
void gw_analysis_gap(struct gw_analysis *a);

/* End of input: process what was pushed since the last 1024-frame boundary (the push works in
 * absolute 1024-frame chunks for block-size invariance). Latency of a block's result after its
 * last sample: the tacho curve is final two pulses later, plus the kernel half-width (a few
 * ms) and up to one chunk (20 ms at 51.2 kHz). */
void gw_analysis_flush(struct gw_analysis *a);

/* The speed source, the tacho's health and both speeds, as of the last chunk pushed. */
void gw_analysis_speed(const struct gw_analysis *a, struct gw_analysis_speed *out);

/* Samples per reference revolution and max order in use, for messages and CSV headers. */
int gw_analysis_samples_per_rev(const struct gw_analysis *a);
double gw_analysis_max_order(const struct gw_analysis *a);

#endif
