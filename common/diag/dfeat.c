#include "dfeat.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define G_MS2 9.80665

const char *gw_dgroup_name(enum gw_dgroup g)
{
	static const char *const names[] = { "sun", "planet", "ring" };

	return (unsigned)g < GW_DGROUP_COUNT ? names[g] : "?";
}

void gw_dfeat_line_key(const char *family, const struct gw_sideband_line *l, char *out,
		       size_t size)
{
	snprintf(out, size, "%s.m%dk%+dj%+d", family, l->m, l->k, l->j);
}

static struct gw_dfeat *add(struct gw_dvec *v, const char *sensor, int idx, enum gw_dgroup g,
			    bool env, double order, double db)
{
	struct gw_dfeat *f;

	if (v->n >= GW_DFEAT_MAX || !isfinite(db))
		return NULL;
	f = &v->f[v->n++];
	memset(f, 0, sizeof *f);
	snprintf(f->name, sizeof f->name, "%s.", sensor);
	f->key_at = (unsigned)strlen(f->name);
	f->sensor = idx;
	f->group = g;
	f->envelope = env;
	f->order = order;
	f->db = db;
	return f;
}

void gw_dvec_from_result(const struct gw_analysis_result *r, const struct gw_rig *rig,
			 struct gw_dvec *v)
{
	/* analysis families in dgroup order; pp is the healthy planet-pass comb, not a fault */
	static const enum gw_family fam_of[GW_DGROUP_COUNT] = { GW_FAMILY_SUN, GW_FAMILY_PLANET,
								GW_FAMILY_RING };
	const double dur_s = r->t_end_s - r->t_start_s;

	v->t_start_s = r->t_start_s;
	v->t_end_s = r->t_end_s;
	v->rpm_mean = r->rpm_mean;
	v->rpm_min = r->rpm_min;
	v->rpm_max = r->rpm_max;
	v->rpm_per_s = dur_s > 0 ? (r->rpm_max - r->rpm_min) / dur_s : 0;
	v->block = (unsigned long long)r->block;
	v->bins_per_order = r->carrier_revs;
	v->n = 0;
	v->n_sensors = r->n_accel < GW_MAX_SENSORS ? r->n_accel : GW_MAX_SENSORS;
	for (size_t s = 0; s < v->n_sensors; s++) {
		const struct gw_accel_result *a = &r->accel[s];
		const struct gw_sensor_cfg *sc = gw_rig_sensor_by_channel(rig, a->channel);
		struct gw_dsensor *ds = &v->sensor[s];
		const double var = a->time.rms * a->time.rms - a->time.mean * a->time.mean;
		const double v_per_ms2 = sc ? sc->sensitivity_mv_per_g * 1e-3 / G_MS2 : 0;

		snprintf(ds->name, sizeof ds->name, "%s", a->name);
		ds->std_g = var > 0 ? sqrt(var) / G_MS2 : 0;
		ds->peak_v = a->time.peak * v_per_ms2;
		ds->has_tsa = a->has_tsa && a->gear.tsa_rms > 0;
		if (!ds->has_tsa)
			continue;
		for (int g = 0; g < GW_DGROUP_COUNT; g++) {
			const struct gw_sideband_family *fam = &a->family[fam_of[g]];

			for (size_t i = 0; i < fam->n_lines; i++) {
				const struct gw_sideband_line *l = &fam->line[i];
				struct gw_dfeat *f;

				if (l->shared)
					continue;
				f = add(v, a->name, (int)s, (enum gw_dgroup)g, false, l->carrier_order,
					l->db_re_tsa);
				if (!f)
					continue;
				f->on_bin = l->on_bin;
				gw_dfeat_line_key(gw_dgroup_name((enum gw_dgroup)g), l, f->name + f->key_at,
						  sizeof f->name - f->key_at);
			}
		}
		for (int e = 0; e < GW_ANALYSIS_ENV_LINES; e++) {
			const struct gw_env_line *l = &a->env[e];
			enum gw_dgroup g = GW_DGROUP_RING;
			struct gw_dfeat *f;

			if (!l->what)
				continue;
			if (strcmp(l->what, "sun") == 0)
				g = GW_DGROUP_SUN;
			else if (strcmp(l->what, "planet") == 0)
				g = GW_DGROUP_PLANET;
			f = add(v, a->name, (int)s, g, true, l->order / (r->ref == GW_SHAFT_CARRIER ? 1 :
				(r->carrier_revs > 0 ? r->ref_revs / r->carrier_revs : 1)),
				l->amp > 0 ? 20 * log10(l->amp / a->gear.tsa_rms) : NAN);
			if (f)
				snprintf(f->name + f->key_at, sizeof f->name - f->key_at,
					 "env.%s%d", l->what, l->harmonic);
		}
	}
}

int gw_dvec_find(const struct gw_dvec *v, const char *name)
{
	for (size_t i = 0; i < v->n; i++)
		if (strcmp(v->f[i].name, name) == 0)
			return (int)i;
	return -1;
}
