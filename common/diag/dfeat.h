/* The diagnostic feature vector of one analysis block: what the signatures, the baseline and
 * the diagnosis compare, all taken from the same gw_analysis_result the daemon publishes.
 *
 * For every accelerometer and every fault family (sun, planet, ring; metrics.h, docs/theory.md §3)
 * each sideband line that is NOT shared with another family (the two combs share lines: only
 * lines of one family say which component is damaged), in dB re the block's TSA RMS; and the
 * envelope order spectrum at the sun, planet and ring fault orders (harmonics 1..3), in dB
 * re the TSA RMS. Ratios, not g: amplitudes scale with speed squared (docs/theory.md §5).
 * Names: "<sensor>.<key>", key "planet.m1k-2j+1" (family, mesh harmonic m, sideband k,
 * window offset j: the planet family has up to three lines per m and k, docs/theory.md §3)
 * or "env.sun1" (envelope, what, harmonic). The key is the same for every sensor, so that a
 * signature made with one sensor layout weighs the lines of any other.
 * Per sensor also the health figures the sensor-fault checks need (standard deviation in g,
 * peak in volts). */
#ifndef GW_DFEAT_H
#define GW_DFEAT_H

#include <stdbool.h>
#include <stddef.h>

#include "dsp/analysis.h"
#include "dsp/rig.h"

#define GW_DFEAT_MAX 1024
#define GW_DFEAT_NAME_MAX (GW_NAME_MAX + 24)

enum gw_dgroup { GW_DGROUP_SUN, GW_DGROUP_PLANET, GW_DGROUP_RING, GW_DGROUP_COUNT };
const char *gw_dgroup_name(enum gw_dgroup g); /* "sun", "planet", "ring" */

struct gw_dfeat {
	char name[GW_DFEAT_NAME_MAX]; /* "ring_a.planet.m1k-2j+1" */
	unsigned key_at;              /* the key starts at name + key_at (after "<sensor>.") */
	int sensor;                   /* index in the result's accelerometers */
	enum gw_dgroup group;
	bool envelope;
	double order;                 /* carrier orders */
	double db;                    /* dB re TSA RMS */
	bool on_bin;                  /* read leakage-free at its bin (metrics.h); else Hann */
};

struct gw_dsensor {
	char name[GW_NAME_MAX];
	double std_g, peak_v;
	bool has_tsa;
};

struct gw_dvec {
	double t_start_s, t_end_s;
	double rpm_mean, rpm_min, rpm_max;
	double rpm_per_s;             /* (rpm_max - rpm_min) over the block's duration */
	unsigned long long block;
	double bins_per_order;        /* spectral bins per carrier order: the block's carrier
				       * revolutions (the resolution the lines were read at) */
	size_t n_sensors;
	struct gw_dsensor sensor[GW_MAX_SENSORS];
	size_t n;
	struct gw_dfeat f[GW_DFEAT_MAX];
};

/* Fill v from r. rig gives the sensors' sensitivities (for volts). Sensors without a TSA
 * give no line features. */
void gw_dvec_from_result(const struct gw_analysis_result *r, const struct gw_rig *rig,
			 struct gw_dvec *v);

/* The key of a sideband line of the named family: "planet.m1k-2j+1". */
void gw_dfeat_line_key(const char *family, const struct gw_sideband_line *l, char *out,
		       size_t size);

static inline const char *gw_dfeat_key(const struct gw_dfeat *f)
{
	return f->name + f->key_at;
}

/* Index of the feature named name, or -1. */
int gw_dvec_find(const struct gw_dvec *v, const char *name);

#endif
