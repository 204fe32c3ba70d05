#include "rig.h"

const char *gw_shaft_name(enum gw_shaft s)
{
	return s == GW_SHAFT_CARRIER ? "carrier" : "input";
}
