/* The machine as the analysis sees it: one planetary stage (dsp/kinematics.h), the
 * accelerometers on its ring and the tacho on one of its shafts, each with the stream channel
 * it is read from. The configuration's [gearbox], [sensor.NAME] and [tacho] sections hold
 * them (conf/config.h embeds these structs), and a recording's sidecar describes the same
 * (io/sidecar.h); the analysis borrows them through a struct gw_rig. */
#ifndef GW_DSP_RIG_H
#define GW_DSP_RIG_H

#include <stdbool.h>
#include <stddef.h>

#include "dsp/kinematics.h"

#define GW_MAX_SENSORS 32      /* a rig PC watching 32 channels live on one core (docs/performance.md) */
#define GW_NAME_MAX 32

/* The shafts a tacho can sit on and the order domain can refer to. */
enum gw_shaft { GW_SHAFT_INPUT, GW_SHAFT_CARRIER };
const char *gw_shaft_name(enum gw_shaft s); /* "input", "carrier" */

struct gw_sensor_cfg {
	char name[GW_NAME_MAX];       /* NAME of [sensor.NAME] */
	int channel;                  /* 0-based index in the sample stream */
	double sensitivity_mv_per_g;
	double angle_deg;             /* position on the ring, from the reference mark */
	int line;                     /* where its section starts, for messages */
};

struct gw_tacho_cfg {
	int channel;
	int pulses_per_rev;
	enum gw_shaft shaft;
	double threshold_v;
	double hysteresis_v;
};

/* A view of one rig; it points into its owner (a configuration), which must outlive the
 * call it is handed to. */
struct gw_rig {
	const struct gw_gearbox *gearbox;
	const struct gw_sensor_cfg *sensor;
	size_t n_sensors;
	const struct gw_tacho_cfg *tacho;   /* NULL: no tacho channel */
};

/* A channel map that owns its sensors and tacho: the configuration's, or what a recording's
 * sidecar says (io/sidecar.h), which replaces it for that recording. */
struct gw_chanmap {
	struct gw_sensor_cfg sensor[GW_MAX_SENSORS];
	size_t n_sensors;
	struct gw_tacho_cfg tacho;
	bool has_tacho;
};

/* The sensor of rig on channel, or NULL. */
const struct gw_sensor_cfg *gw_rig_sensor_by_channel(const struct gw_rig *rig, int channel);

#endif
