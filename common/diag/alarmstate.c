#include "alarmstate.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>

struct gw_alarmstate {
	struct gw_alarmstate_opts o;
	unsigned char raw[GW_ALARMSTATE_MAX_N]; /* circular window of raw levels */
	int fill, next;
	enum gw_level state, acked_level;
	bool acked;
	unsigned long age;
};

int gw_alarmstate_new(const struct gw_alarmstate_opts *o, struct gw_alarmstate **out)
{
	struct gw_alarmstate *s;

	if (!(o->danger >= o->alert) || !(o->hysteresis >= 0) || o->k < 1 || o->k > o->n ||
	    o->n > GW_ALARMSTATE_MAX_N)
		return -EINVAL;
	s = calloc(1, sizeof *s);
	if (!s)
		return -ENOMEM;
	s->o = *o;
	*out = s;
	return 0;
}

void gw_alarmstate_free(struct gw_alarmstate *s)
{
	free(s);
}

static enum gw_level raw_level(const struct gw_alarmstate *s, double v)
{
	const double h = s->o.hysteresis;

	if (v >= s->o.danger || (s->state == GW_LEVEL_DANGER && v >= s->o.danger - h))
		return GW_LEVEL_DANGER;
	if (v >= s->o.alert || (s->state >= GW_LEVEL_ALERT && v >= s->o.alert - h))
		return GW_LEVEL_ALERT;
	return GW_LEVEL_OK;
}

bool gw_alarmstate_update(struct gw_alarmstate *s, double value)
{
	enum gw_level next = GW_LEVEL_OK;
	const bool was_acked = s->acked;
	const enum gw_level was = s->state;

	if (isnan(value))
		return false;
	s->raw[s->next] = (unsigned char)raw_level(s, value);
	s->next = (s->next + 1) % s->o.n;
	if (s->fill < s->o.n)
		s->fill++;
	for (int level = GW_LEVEL_DANGER; level > GW_LEVEL_OK; level--) {
		int count = 0;

		for (int i = 0; i < s->fill; i++)
			count += s->raw[i] >= level;
		if (count >= s->o.k) {
			next = (enum gw_level)level;
			break;
		}
	}
	s->state = next;
	if (next == GW_LEVEL_OK || next > s->acked_level)
		s->acked = false;
	s->age = next == was ? s->age + 1 : 0;
	return next != was || s->acked != was_acked;
}

enum gw_level gw_alarmstate_state(const struct gw_alarmstate *s)
{
	return s->state;
}

bool gw_alarmstate_acked(const struct gw_alarmstate *s)
{
	return s->acked;
}

unsigned long gw_alarmstate_age(const struct gw_alarmstate *s)
{
	return s->age;
}

int gw_alarmstate_ack(struct gw_alarmstate *s)
{
	if (s->state == GW_LEVEL_OK)
		return -ENOENT;
	s->acked = true;
	s->acked_level = s->state;
	return 0;
}
