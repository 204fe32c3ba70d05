#include "rig.h"

const char *gw_shaft_name(enum gw_shaft s)
{
	return s == GW_SHAFT_CARRIER ? "carrier" : "input";
}

const struct gw_sensor_cfg *gw_rig_sensor_by_channel(const struct gw_rig *rig, int channel)
{
	for (size_t i = 0; i < rig->n_sensors; i++)
		if (rig->sensor[i].channel == channel)
			return &rig->sensor[i];
	return NULL;
}
