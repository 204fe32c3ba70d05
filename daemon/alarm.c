#include "alarm.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct rule {
	struct gw_alarm_cfg cfg;
	double baseline;
	enum gw_level level, pending;
	int count;
	bool seen;
	double value;              /* last value compared (dB when over_baseline) */
	double raw;                /* last feature value */
};

struct gw_alarms {
	struct rule rule[GW_MAX_ALARMS];
	size_t n;
	enum gw_level state, previous;
};

/* Features named *_db are already levels in dB (sideband families): their rise over the
 * baseline is a difference, and their baseline may be any finite number. */
static bool is_db_feature(const char *name)
{
	size_t n = strlen(name);

	return n >= 3 && strcmp(name + n - 3, "_db") == 0;
}

#define LEVELS_PREFIX "levels."

/* A rule on levels.<sensor>.<level>: the sensor must be one of cfg's and the level one the
 * levels compute (a misspelt name would never fire). *block gets the block feature of the
 * same definition, whose learned value an over_baseline rule compares with. */
static int check_levels_name(const struct gw_config *cfg, const struct gw_alarm_cfg *ac,
			     char block[GW_FEATURE_MAX], char err[GW_ERR_MAX])
{
	static const char *const what[] = { "rms", "peak", "crest", "kurtosis", "velocity_rms" };
	const char *name = ac->feature + strlen(LEVELS_PREFIX), *dot = strrchr(name, '.');

	for (size_t i = 0; dot && i < cfg->n_sensors; i++) {
		if (strlen(cfg->sensor[i].name) != (size_t)(dot - name) ||
		    strncmp(cfg->sensor[i].name, name, (size_t)(dot - name)) != 0)
			continue;
		for (size_t k = 0; k < sizeof what / sizeof what[0]; k++)
			if (strcmp(dot + 1, what[k]) == 0) {
				snprintf(block, GW_FEATURE_MAX, "%.*s.%s", (int)(dot - name), name,
					 k == 4 ? "vel_rms" : what[k]);
				return 0;
			}
	}
	snprintf(err, GW_ERR_MAX, "%.300s:%d: [alarm.%s] feature '%s': expected levels.SENSOR."
		 "LEVEL with SENSOR a [sensor.NAME] and LEVEL one of rms, peak, crest, kurtosis, "
		 "velocity_rms", cfg->path, ac->line, ac->name, ac->feature);
	return -EINVAL;
}

int gw_alarms_new(const struct gw_config *cfg, const struct gw_featref *baseline,
		  struct gw_alarms **out, char err[GW_ERR_MAX])
{
	struct gw_alarms *a = calloc(1, sizeof *a);

	if (!a)
		return -ENOMEM;
	for (size_t i = 0; i < cfg->n_alarms; i++) {
		struct rule *r = &a->rule[a->n++];
		char ref[GW_FEATURE_MAX];

		r->cfg = cfg->alarm[i];
		snprintf(ref, sizeof ref, "%s", r->cfg.feature);
		if (strncmp(r->cfg.feature, LEVELS_PREFIX, strlen(LEVELS_PREFIX)) == 0 &&
		    check_levels_name(cfg, &r->cfg, ref, err) < 0) {
			free(a);
			return -EINVAL;
		}
		if (!r->cfg.over_baseline)
			continue;
		const bool db = is_db_feature(r->cfg.feature);

		if (!baseline || gw_featref_get(baseline, ref, &r->baseline) < 0 ||
		    !(db ? isfinite(r->baseline) : r->baseline > 0)) {
			snprintf(err, GW_ERR_MAX, "%.300s:%d: [alarm.%s]: over_baseline needs a %s "
				 "value of '%s' in [baseline] path%s", cfg->path, r->cfg.line,
				 r->cfg.name, db ? "finite" : "positive", ref,
				 baseline ? "" : " (none configured)");
			free(a);
			return -EINVAL;
		}
	}
	*out = a;
	return 0;
}

void gw_alarms_free(struct gw_alarms *a)
{
	free(a);
}

void gw_alarms_inherit(struct gw_alarms *a, const struct gw_alarms *old)
{
	for (size_t i = 0; i < a->n; i++)
		for (size_t j = 0; j < old->n; j++)
			if (strcmp(a->rule[i].cfg.name, old->rule[j].cfg.name) == 0) {
				a->rule[i].level = old->rule[j].level;
				a->rule[i].seen = old->rule[j].seen;
				a->rule[i].value = old->rule[j].value;
				a->rule[i].raw = old->rule[j].raw;
			}
	a->state = a->previous = old->state;
	for (size_t i = 0; i < a->n; i++)
		if (a->rule[i].level > a->state)
			a->state = a->rule[i].level;
}

void gw_alarms_begin(struct gw_alarms *a)
{
	(void)a;
}

void gw_alarms_feature(struct gw_alarms *a, const char *name, double value)
{
	for (size_t i = 0; i < a->n; i++) {
		struct rule *r = &a->rule[i];
		double v = value;
		enum gw_level raw;

		if (strcmp(r->cfg.feature, name) != 0 || !isfinite(value))
			continue;
		if (r->cfg.over_baseline) {
			if (is_db_feature(name)) {
				v = value - r->baseline;
			} else {
				if (!(value > 0))
					continue;
				v = 20 * log10(value / r->baseline);
			}
		}
		r->seen = true;
		r->raw = value;
		r->value = v;
		raw = v >= r->cfg.danger ? GW_LEVEL_DANGER
		      : v >= r->cfg.alert ? GW_LEVEL_ALERT : GW_LEVEL_OK;
		if (raw == r->level) {
			r->count = 0;
			continue;
		}
		if (raw != r->pending || r->count == 0) {
			r->pending = raw;
			r->count = 0;
		}
		if (++r->count >= r->cfg.persist_blocks) {
			r->level = raw;
			r->count = 0;
		}
	}
}

bool gw_alarms_end(struct gw_alarms *a)
{
	enum gw_level s = GW_LEVEL_OK;

	for (size_t i = 0; i < a->n; i++)
		if (a->rule[i].level > s)
			s = a->rule[i].level;
	if (s == a->state)
		return false;
	a->previous = a->state;
	a->state = s;
	return true;
}

enum gw_level gw_alarms_state(const struct gw_alarms *a)
{
	return a->state;
}

enum gw_level gw_alarms_previous(const struct gw_alarms *a)
{
	return a->previous;
}

json_t *gw_alarms_rules_json(const struct gw_alarms *a)
{
	json_t *arr = json_array();

	for (size_t i = 0; i < a->n; i++) {
		const struct rule *r = &a->rule[i];
		json_t *o;

		if (!r->seen)
			continue;
		o = json_pack("{s:s,s:s,s:f,s:f,s:f,s:s,s:b}", "alarm", r->cfg.name, "feature",
			      r->cfg.feature, "value", r->value, "alert", r->cfg.alert, "danger",
			      r->cfg.danger, "level", gw_level_name(r->level), "over_baseline",
			      r->cfg.over_baseline);
		if (r->cfg.over_baseline) {
			json_object_set_new(o, "baseline", json_real(r->baseline));
			json_object_set_new(o, "feature_value", json_real(r->raw));
		}
		json_array_append_new(arr, o);
	}
	return arr;
}
