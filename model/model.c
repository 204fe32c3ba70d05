#include "model.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/sidecar.h"
#include "linalg.h"
#include "newmark.h"
#include "planar.h"
#include "structure.h"
#include "tvms.h"

#define G_MPS2 9.80665
#define CACHE_SLOTS 2048           /* distinct step states met; the rig needs a few hundred */
#define SWITCH_LEVELS 16           /* resolution of a switching instant within a step */
#define WINDOW_TABLE 4096
#define TACHO_DUTY 0.25
#define MAX_PLANETS 12
#define PL_BLOCK 1024

enum body { B_CARRIER, B_RING, B_SUN, B_PLANET };

struct mesh {
	int i_gear, i_carrier, i_planet; /* DOF indices */
	double c_carrier, c_planet;      /* deflection = u_gear + c_carrier u_c + c_planet u_p */
	double offset_m;                 /* + this, from a planet position error */
};

/* A mesh over one step: its code at the start (old) and end (new) and for how many
 * SWITCH_LEVELS-ths of the step it had the new one. The step uses the time-weighted stiffness,
 * so a switching instant is resolved to dt / SWITCH_LEVELS instead of dt: without it the
 * switching jitter raises a broadband floor (about -50 dB re the mesh line at 890 rpm). */
typedef uint16_t step_state;
#define STEP_STATE(old, new, level) ((step_state)((old) | (new) << 3 | (level) << 6))

struct slot {
	bool used;
	step_state key[2 * MAX_PLANETS];
};

enum chan_kind { CH_NONE, CH_ACCEL, CH_TACHO };

struct channel {
	enum chan_kind kind;
	int sensor;                      /* index into sensor arrays */
};

struct gw_model {
	struct gw_planar *planar;        /* the planar model: everything below but the output */
	double *pl_buf;                  /* its accelerations, PL_BLOCK frames */
	size_t n;                        /* DOF */
	int np;                          /* planets */
	char names[GW_MODEL_MAX_DOF][24];
	double m_diag[GW_MODEL_MAX_DOF];
	double *kc, *kmean, *c;          /* n x n */
	struct gw_csr c_csr;             /* c, compressed: the hot path's copy */
	double f[GW_MODEL_MAX_DOF];          /* the load torque alone */
	double f_step[GW_MODEL_MAX_DOF];     /* with the mesh offsets' share of this step */
	bool has_offset;
	double q[GW_MODEL_MAX_DOF], v[GW_MODEL_MAX_DOF], a[GW_MODEL_MAX_DOF];
	struct mesh mesh[2][2 * MAX_PLANETS]; /* [stage][sun meshes, ring meshes] */
	double f_ring_static[MAX_PLANETS];   /* test stage ring mesh forces at mean stiffness */
	struct gw_tvms tvms;
	double k_code[2][8];                 /* stiffness by [ring][code] */
	struct gw_newmark nm;
	double *work, *work2;                /* n x n assembly scratch */
	/* K_eff^-1 cache keyed by the mesh-state key */
	struct slot *slot;                   /* CACHE_SLOTS */
	double *slot_l;                      /* CACHE_SLOTS x n x n */
	uint8_t code_prev[2 * MAX_PLANETS];  /* mesh codes at the end of the last step */
	uint64_t key_prev;                   /* the same, packed (gw_tvms_codes) */
	const double *steady_inv;            /* the last step's inverse if no mesh switched in it */
	size_t cache_misses;
	/* kinematics */
	double carrier_per_input;            /* carrier revs per input revs */
	int zr;
	const struct gw_profile *profile;
	size_t cursor;
	/* time */
	double dt_out;
	int n_sub;
	uint64_t frame;                      /* next frame index */
	double max_mode_hz;
	/* sensors */
	size_t n_sensors;
	double sensor_angle_rad[GW_MAX_SENSORS];
	double volts_per_mps2[GW_MAX_SENSORS];
	struct gw_path path[GW_MAX_SENSORS];
	double sensor_out[GW_MAX_SENSORS];    /* last anti-aliased value, m/s^2 */
	double win[GW_MAX_SENSORS][MAX_PLANETS]; /* planet-pass windows, held over a frame */
	double global_gain, pp_gain, m_ring_local;
	double window[WINDOW_TABLE + 1];
	size_t n_channels;
	struct channel channel[GW_MAX_CHANNELS];
	int tacho_ppr;
	bool tacho_carrier;
	double tacho_prev_x;
	double noise_v[GW_MAX_SENSORS];
	uint64_t rng[4];
	bool have_spare;
	double spare;
};

int gw_condition_parse(const char *s, enum gw_condition *out)
{
	static const char *const names[] = { "healthy", "spall", "crack", "combined" };

	for (int i = 0; i < 4; i++)
		if (strcmp(s, names[i]) == 0) {
			*out = (enum gw_condition)i;
			return 0;
		}
	return -EINVAL;
}

const char *gw_condition_name(enum gw_condition c)
{
	switch (c) {
	case GW_COND_SPALL:
		return "spall";
	case GW_COND_CRACK:
		return "crack";
	case GW_COND_COMBINED:
		return "combined";
	case GW_COND_HEALTHY:
		break;
	}
	return "healthy";
}

int gw_model_kind_parse(const char *s, enum gw_model_kind *out)
{
	for (int i = 0; gw_model_kind_names[i]; i++)
		if (strcmp(s, gw_model_kind_names[i]) == 0) {
			*out = (enum gw_model_kind)i;
			return 0;
		}
	return -EINVAL;
}

const char *gw_model_kind_name(enum gw_model_kind k)
{
	return k == GW_MODEL_PLANAR ? "planar" : "torsional";
}

void gw_sim_opts_default(struct gw_sim_opts *o)
{
	*o = (struct gw_sim_opts){
		.condition = GW_COND_HEALTHY, .spall_severity = 1.0, .crack_severity = 1.0,
		.load_nm = NAN, .rate_hz = 51200, .noise_g = 0, .seed = 1, .profile = NULL,
		.model = GW_MODEL_PLANAR,
	};
}

/* xoshiro256** seeded through splitmix64 (Blackman & Vigna): fast, reproducible noise. */
static uint64_t splitmix64(uint64_t *x)
{
	uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);

	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
	return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k)
{
	return (x << k) | (x >> (64 - k));
}

static uint64_t xoshiro(uint64_t *s)
{
	const uint64_t r = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;

	s[2] ^= s[0];
	s[3] ^= s[1];
	s[1] ^= s[2];
	s[0] ^= s[3];
	s[2] ^= t;
	s[3] = rotl(s[3], 45);
	return r;
}

static double gaussian(struct gw_model *m)
{
	if (m->have_spare) {
		m->have_spare = false;
		return m->spare;
	}
	double u1, u2;

	do
		u1 = (double)(xoshiro(m->rng) >> 11) * 0x1.0p-53;
	while (u1 <= 0.0);
	u2 = (double)(xoshiro(m->rng) >> 11) * 0x1.0p-53;
	const double r = sqrt(-2.0 * log(u1));

	m->spare = r * sin(2.0 * M_PI * u2);
	m->have_spare = true;
	return r * cos(2.0 * M_PI * u2);
}

static size_t idx(const struct gw_model *m, int stage, int body)
{
	return (size_t)stage * (size_t)(3 + m->np) + (size_t)body;
}

static void add_spring(double *k, size_t n, size_t i, size_t j, double kij)
{
	/* between DOF i and j (j == SIZE_MAX: ground) */
	k[i * n + i] += kij;
	if (j == SIZE_MAX)
		return;
	k[j * n + j] += kij;
	k[i * n + j] -= kij;
	k[j * n + i] -= kij;
}

static void add_mesh(double *k, size_t n, const struct mesh *me, double kj)
{
	const int id[3] = { me->i_gear, me->i_carrier, me->i_planet };
	const double c[3] = { 1.0, me->c_carrier, me->c_planet };

	for (int a = 0; a < 3; a++)
		for (int b = 0; b < 3; b++)
			k[(size_t)id[a] * n + (size_t)id[b]] += kj * c[a] * c[b];
}

static double deflection(const struct mesh *me, const double *q)
{
	return q[me->i_gear] + me->c_carrier * q[me->i_carrier] + me->c_planet * q[me->i_planet] +
	       me->offset_m;
}

/* A mesh offset d adds -k d v to the load (from the energy k (v q + d)^2 / 2). */
static void add_offset_load(double *f, const struct mesh *me, double k)
{
	const double g = -k * me->offset_m;

	f[me->i_gear] += g;
	f[me->i_carrier] += g * me->c_carrier;
	f[me->i_planet] += g * me->c_planet;
}

/* Mesh stiffness over a step; the reaction stage (stage 1) takes the contact bits only. */
static double step_stiffness(const struct gw_model *m, int stage, int j, step_state st)
{
	const unsigned mask = stage == 0 ? 7u : GW_TVMS_DOUBLE;
	const double k_old = m->k_code[j >= m->np][st & mask];
	const double k_new = m->k_code[j >= m->np][(st >> 3) & mask];
	const double f = (double)(st >> 6) / SWITCH_LEVELS;

	return k_old + f * (k_new - k_old);
}

static void assemble(const struct gw_model *m, const step_state *st, double *k)
{
	const size_t n = m->n;

	memcpy(k, m->kc, n * n * sizeof *k);
	for (int s = 0; s < 2; s++)
		for (int j = 0; j < 2 * m->np; j++)
			add_mesh(k, n, &m->mesh[s][j], step_stiffness(m, s, j, st[j]));
}

static void steady_states(const struct gw_model *m, const uint8_t *code, step_state *st)
{
	for (int j = 0; j < 2 * m->np; j++)
		st[j] = STEP_STATE(code[j], code[j], SWITCH_LEVELS);
}

static double carrier_revs(struct gw_model *m, double t)
{
	return gw_profile_revs(m->profile, t, &m->cursor) * m->carrier_per_input;
}

static const double *keff_inverse(struct gw_model *m, const step_state *st)
{
	const size_t n = m->n, bytes = 2 * (size_t)m->np * sizeof *st;
	uint64_t hash = 0xcbf29ce484222325ULL; /* FNV-1a */

	for (int j = 0; j < 2 * m->np; j++) {
		hash ^= st[j];
		hash *= 0x100000001b3ULL;
	}
	size_t h = (size_t)(hash >> 40) % CACHE_SLOTS;

	for (size_t probe = 0; probe < 8; probe++) {
		const size_t s = (h + probe) % CACHE_SLOTS;

		if (m->slot[s].used && memcmp(m->slot[s].key, st, bytes) == 0)
			return m->slot_l + s * n * n;
		if (!m->slot[s].used) {
			h = s;
			break;
		}
	}
	/* eight occupied probes: overwrite the home slot (a cache, not a store) */
	m->cache_misses++;
	double *inv = m->slot_l + h * n * n;

	assemble(m, st, m->work);
	gw_newmark_keff(&m->nm, m->work, m->m_diag, m->c, m->work, n);
	/* K_eff = K + a0 M + a1 C is positive definite whenever M is (K >= 0) */
	if (gw_newmark_invert(m->work, inv, m->work2, n) < 0) {
		m->slot[h].used = false;
		return NULL;
	}
	m->slot[h].used = true;
	memcpy(m->slot[h].key, st, bytes);
	return inv;
}

static double window_at(const struct gw_model *m, double angle_rad)
{
	double x = angle_rad / (2.0 * M_PI);

	x -= floor(x);
	x *= WINDOW_TABLE;
	const size_t i = (size_t)x;
	const double f = x - (double)i;

	return m->window[i] + f * (m->window[i + 1] - m->window[i]);
}

static int modes_of(const struct gw_model *m, double *hz, double *share, double *scratch_a,
		    double *scratch_v)
{
	const size_t n = m->n;
	double w[GW_MODEL_MAX_DOF];

	for (size_t i = 0; i < n; i++)
		for (size_t j = 0; j < n; j++)
			scratch_a[i * n + j] = m->kmean[i * n + j] / sqrt(m->m_diag[i] * m->m_diag[j]);
	if (gw_jacobi_eigen(scratch_a, w, scratch_v, n) < 0)
		return -EDOM;
	for (size_t j = 0; j < n; j++) {
		hz[j] = sqrt(fmax(w[j], 0.0)) / (2.0 * M_PI);
		if (share) {
			double sum = 0;

			for (size_t i = 0; i < n; i++)
				sum += scratch_v[i * n + j] * scratch_v[i * n + j];
			for (size_t i = 0; i < n; i++)
				share[j * n + i] = scratch_v[i * n + j] * scratch_v[i * n + j] / sum;
		}
	}
	return 0;
}

int gw_model_modes(const struct gw_model *m, double *hz, double *share)
{
	if (m->planar)
		return gw_planar_modes(m->planar, hz, share);
	const size_t n = m->n;
	double *a = malloc(2 * n * n * sizeof *a);
	int r;

	if (!a)
		return -ENOMEM;
	r = modes_of(m, hz, share, a, a + n * n);
	free(a);
	return r;
}

static int build_channels(struct gw_model *m, const struct gw_config *cfg, char err[GW_ERR_MAX])
{
	struct gw_sidecar *sc = malloc(sizeof *sc);

	if (!sc)
		return -ENOMEM;
	gw_config_sidecar(cfg, 1.0, sc);
	m->n_channels = sc->n_channels;
	for (size_t ch = 0; ch < sc->n_channels; ch++) {
		const struct gw_sensor_cfg *s = gw_config_sensor_by_channel(cfg, (int)ch);

		m->channel[ch].kind = sc->channel[ch].kind == GW_CHANNEL_TACHO ? CH_TACHO : CH_NONE;
		if (s) {
			m->channel[ch].kind = CH_ACCEL;
			m->channel[ch].sensor = (int)(s - cfg->sensor);
		}
	}
	free(sc);
	(void)err;
	return 0;
}

/* The rig the model is of, and options it can run with. 0 or -EINVAL with err set. */
static int check_rig(const struct gw_config *cfg, const struct gw_sim_opts *o,
		     struct gw_contact *contact, char err[GW_ERR_MAX])
{
	const struct gw_gearbox *g = &cfg->gearbox;

	if (g->held != GW_MEMBER_RING || g->input != GW_MEMBER_SUN || g->n_planets > MAX_PLANETS) {
		snprintf(err, GW_ERR_MAX, "%.300s: the model is of the rig: ring held, sun input, "
			 "at most %d planets", cfg->path, MAX_PLANETS);
		return -EINVAL;
	}
	if (!o->profile || !(o->rate_hz >= 100 && o->rate_hz <= 1e7) || !(o->noise_g >= 0)) {
		snprintf(err, GW_ERR_MAX, "a profile, a rate in [100, 1e7] Hz and noise >= 0 are needed");
		return -EINVAL;
	}
	if (gw_kin_contact_ratios(g, contact) < 0) {
		snprintf(err, GW_ERR_MAX, "%.300s: [gearbox]: invalid geometry", cfg->path);
		return -EINVAL;
	}
	return 0;
}

/* The n x n matrices, the assembly scratch and the K_eff^-1 cache. */
static int alloc_matrices(struct gw_model *m, char err[GW_ERR_MAX])
{
	const size_t n = m->n;

	m->kc = calloc(n * n, sizeof *m->kc);
	m->kmean = calloc(n * n, sizeof *m->kmean);
	m->c = calloc(n * n, sizeof *m->c);
	m->work = calloc(n * n, sizeof *m->work);
	m->work2 = calloc(n * n, sizeof *m->work2);
	m->slot = calloc(CACHE_SLOTS, sizeof *m->slot);
	m->slot_l = calloc(CACHE_SLOTS * n * n, sizeof *m->slot_l);
	if (!m->kc || !m->kmean || !m->c || !m->work || !m->work2 || !m->slot || !m->slot_l) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		return -ENOMEM;
	}
	return 0;
}

/* The mesh stiffness of the condition's defects, and its table by mesh code. */
static int build_mesh_stiffness(struct gw_model *m, const struct gw_config *cfg,
				const struct gw_sim_opts *o, char err[GW_ERR_MAX])
{
	const enum gw_condition e = o->condition;
	const double spall = (e == GW_COND_SPALL || e == GW_COND_COMBINED) ? o->spall_severity : 0;
	const double crack = (e == GW_COND_CRACK || e == GW_COND_COMBINED) ? o->crack_severity : 0;
	const int r = gw_tvms_init(&m->tvms, cfg, spall, crack, err);

	if (r < 0)
		return r;
	for (int ring = 0; ring < 2; ring++)
		for (unsigned cd = 0; cd < 8; cd++)
			m->k_code[ring][cd] = gw_tvms_stiffness(&m->tvms, ring, cd);
	return 0;
}

/* Base radii and the centre distance (m), and the cosines of the operating pressure angles. */
struct geometry {
	double rb_s, rb_p, rb_r, a, kap_s, kap_r;
};

static struct geometry geometry_of(const struct gw_gearbox *g, const struct gw_contact *contact)
{
	const double alpha0 = g->pressure_angle_deg * M_PI / 180.0, mod = g->module_mm * 1e-3;
	struct geometry geo;

	geo.rb_s = mod * g->zs / 2 * cos(alpha0);
	geo.rb_p = mod * g->zp / 2 * cos(alpha0);
	geo.rb_r = mod * g->zr / 2 * cos(alpha0);
	geo.a = (contact->centre_sp_mm + contact->centre_rp_mm) / 2.0 * 1e-3;
	geo.kap_s = (geo.rb_s + geo.rb_p) / geo.a;
	geo.kap_r = (geo.rb_r - geo.rb_p) / geo.a;
	return geo;
}

/* The bodies' masses and names, and the meshes between them. */
static void build_bodies(struct gw_model *m, const struct gw_model_cfg *mc,
			 const struct geometry *geo)
{
	static const char *const stage_name[2] = { "test", "reaction" };
	const double rb_s = geo->rb_s, rb_p = geo->rb_p, rb_r = geo->rb_r, a = geo->a;

	for (int s = 0; s < 2; s++) {
		m->m_diag[idx(m, s, B_CARRIER)] = mc->carrier_inertia_kgm2 / (a * a) +
			m->np * mc->planet_mass_kg;
		m->m_diag[idx(m, s, B_RING)] = (mc->ring_inertia_kgm2 +
			(s == 0 ? mc->arm_inertia_kgm2 : 0)) / (rb_r * rb_r);
		m->m_diag[idx(m, s, B_SUN)] = mc->sun_inertia_kgm2 / (rb_s * rb_s);
		snprintf(m->names[idx(m, s, B_CARRIER)], 24, "%s.carrier", stage_name[s]);
		snprintf(m->names[idx(m, s, B_RING)], 24, "%s.ring", stage_name[s]);
		snprintf(m->names[idx(m, s, B_SUN)], 24, "%s.sun", stage_name[s]);
		for (int p = 0; p < m->np; p++) {
			const size_t ip = idx(m, s, B_PLANET + p);

			m->m_diag[ip] = mc->planet_inertia_kgm2 / (rb_p * rb_p);
			snprintf(m->names[ip], 24, "%s.planet%d", stage_name[s], p + 1);
			m->mesh[s][p] = (struct mesh){
				(int)idx(m, s, B_SUN), (int)idx(m, s, B_CARRIER), (int)ip, -geo->kap_s,
				1.0, 0.0 };
			m->mesh[s][m->np + p] = (struct mesh){
				(int)idx(m, s, B_RING), (int)idx(m, s, B_CARRIER), (int)ip, -geo->kap_r,
				-1.0, 0.0 };
		}
	}
	m->m_ring_local = mc->ring_inertia_kgm2 / (rb_r * rb_r);
}

/* K_c (shafts, hub, supports, coupling), K_mean and the Rayleigh damping C. */
static int build_stiffness_damping(struct gw_model *m, const struct gw_model_cfg *mc,
				   const struct geometry *geo)
{
	const size_t n = m->n;
	const double rb_s = geo->rb_s, rb_r = geo->rb_r, a = geo->a;

	add_spring(m->kc, n, idx(m, 0, B_SUN), idx(m, 1, B_SUN), mc->sun_shaft_nm_per_rad / (rb_s * rb_s));
	add_spring(m->kc, n, idx(m, 0, B_CARRIER), idx(m, 1, B_CARRIER),
		   mc->carrier_hub_nm_per_rad / (a * a));
	add_spring(m->kc, n, idx(m, 1, B_RING), SIZE_MAX,
		   mc->ring_support_reaction_nm_per_rad / (rb_r * rb_r));
	if (mc->ring_support_test_nm_per_rad > 0)
		add_spring(m->kc, n, idx(m, 0, B_RING), SIZE_MAX,
			   mc->ring_support_test_nm_per_rad / (rb_r * rb_r));
	add_spring(m->kc, n, idx(m, 1, B_SUN), SIZE_MAX, mc->motor_coupling_nm_per_rad / (rb_s * rb_s));

	memcpy(m->kmean, m->kc, n * n * sizeof *m->kmean);
	for (int s = 0; s < 2; s++)
		for (int j = 0; j < 2 * m->np; j++)
			add_mesh(m->kmean, n, &m->mesh[s][j], gw_tvms_mean(&m->tvms, j >= m->np));
	for (size_t i = 0; i < n * n; i++)
		m->c[i] = mc->rayleigh_beta_s * m->kmean[i];
	for (size_t i = 0; i < n; i++)
		m->c[i * n + i] += mc->rayleigh_alpha_per_s * m->m_diag[i];
	return gw_csr_from_dense(m->c, n, &m->c_csr);
}

/* The load torque on the test ring and planet 1's position error as mesh offsets. */
static int build_load(struct gw_model *m, const struct gw_model_cfg *mc,
		      const struct gw_sim_opts *o, const struct geometry *geo, char err[GW_ERR_MAX])
{
	const double load = isnan(o->load_nm) ? mc->load_nm : o->load_nm;

	if (!isfinite(load) || fabs(load) > 1e6) {
		snprintf(err, GW_ERR_MAX, "load %g N m is out of range [-1e6, 1e6]", load);
		return -EINVAL;
	}
	m->f[idx(m, 0, B_RING)] = load / geo->rb_r;
	/* planet 1's pin displaced by e along the carrier's rotation shortens both its meshes as a
	 * carrier rotation of e would: d_s = -k_s e, d_r = -k_r e */
	const double e_m = mc->planet1_position_error_um * 1e-6;

	m->mesh[0][0].offset_m = -geo->kap_s * e_m;
	m->mesh[0][m->np].offset_m = -geo->kap_r * e_m;
	m->has_offset = e_m != 0;
	return 0;
}

/* The modes, the integration step they call for, and the Newmark integrator. */
static int build_solver(struct gw_model *m, const struct gw_config *cfg,
			const struct gw_sim_opts *o, char err[GW_ERR_MAX])
{
	const struct gw_model_cfg *mc = &cfg->model;
	const size_t n = m->n;
	double hz[GW_MODEL_MAX_DOF];
	int r = gw_model_modes(m, hz, NULL);

	if (r < 0 || !(hz[0] > 1e-3)) {
		snprintf(err, GW_ERR_MAX, "%.300s: [model]: the stiffness matrix is singular (a body "
			 "is not held: check the supports, shaft and coupling stiffness)", cfg->path);
		return -EINVAL;
	}
	m->max_mode_hz = hz[n - 1];
	m->dt_out = 1.0 / o->rate_hz;
	const double dt_max = 1.0 / (mc->steps_per_mode_period * m->max_mode_hz);

	m->n_sub = (int)ceil(m->dt_out / dt_max - 1e-9);
	if (m->n_sub < 1)
		m->n_sub = 1;
	if (m->n_sub > 100000) {
		snprintf(err, GW_ERR_MAX, "rate %g Hz too low for the model's %g Hz modes", o->rate_hz,
			 m->max_mode_hz);
		return -EINVAL;
	}
	return gw_newmark_init(&m->nm, m->dt_out / m->n_sub, 0.25, 0.5);
}

/* The kinematics of the ring-held, sun-input stage, and the speed profile. */
static int build_kinematics(struct gw_model *m, const struct gw_gearbox *g,
			    const struct gw_sim_opts *o)
{
	struct gw_kinematics kin;
	const int r = gw_kin_compute(g, 1.0, &kin);

	if (r < 0)
		return r;
	m->carrier_per_input = kin.carrier_hz;
	m->zr = g->zr;
	m->profile = o->profile;
	return 0;
}

/* The static ring mesh forces at mean stiffness (the planet-pass path carries the dynamic
 * part), and the start in static equilibrium at the t = 0 mesh state: no start-up transient. */
static int build_initial_state(struct gw_model *m, char err[GW_ERR_MAX])
{
	const size_t n = m->n;
	double qs[GW_MODEL_MAX_DOF];
	step_state st[2 * MAX_PLANETS];
	double *l = m->work;
	int r = gw_model_static(m, qs);

	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "[model]: singular static problem");
		return r;
	}
	for (int p = 0; p < m->np; p++)
		m->f_ring_static[p] = gw_tvms_mean(&m->tvms, 1) * deflection(&m->mesh[0][m->np + p], qs);

	m->key_prev = gw_tvms_codes(&m->tvms, 0.0, m->code_prev);
	steady_states(m, m->code_prev, st);
	assemble(m, st, l);
	r = gw_chol_factor(l, l, n);
	if (r < 0) {
		snprintf(err, GW_ERR_MAX, "[model]: singular stiffness at t = 0");
		return r;
	}
	memcpy(m->q, m->f, n * sizeof *m->q);
	for (int j = 0; j < 2 * m->np; j++)
		add_offset_load(m->q, &m->mesh[0][j], step_stiffness(m, 0, j, st[j]));
	gw_chol_solve(l, m->q, n);
	return 0;
}

/* The output: channels, each sensor's path and scale, the planet-pass window, the tacho and
 * the noise generator. */
static int build_sensors(struct gw_model *m, const struct gw_config *cfg,
			 const struct gw_sim_opts *o, char err[GW_ERR_MAX])
{
	int r = build_channels(m, cfg, err);

	if (r < 0)
		return r;
	m->n_sensors = cfg->n_sensors;
	const double fs_int = o->rate_hz * m->n_sub;

	for (size_t k = 0; k < cfg->n_sensors; k++) {
		m->sensor_angle_rad[k] = cfg->sensor[k].angle_deg * M_PI / 180.0;
		m->volts_per_mps2[k] = cfg->sensor[k].sensitivity_mv_per_g * 1e-3 / G_MPS2;
		m->noise_v[k] = o->noise_g * cfg->sensor[k].sensitivity_mv_per_g * 1e-3;
		r = gw_path_init(&m->path[k], &cfg->structure, o->rate_hz, fs_int, 0.35 * o->rate_hz);
		if (r < 0) {
			snprintf(err, GW_ERR_MAX, "%.300s: [structure]: every mode_hz must be below "
				 "half the sample rate %g Hz", cfg->path, o->rate_hz);
			return r;
		}
	}
	m->global_gain = cfg->structure.global_gain;
	m->pp_gain = cfg->structure.planet_pass_gain;
	const double half_w = cfg->structure.window_width_deg * M_PI / 360.0;

	for (int i = 0; i <= WINDOW_TABLE; i++) {
		double ang = 2.0 * M_PI * i / WINDOW_TABLE;

		if (ang > M_PI)
			ang -= 2.0 * M_PI;
		m->window[i] = fabs(ang) < half_w ? 0.5 * (1.0 + cos(M_PI * ang / half_w)) : 0.0;
	}
	m->tacho_ppr = cfg->tacho.pulses_per_rev;
	m->tacho_carrier = cfg->tacho.shaft == GW_SHAFT_CARRIER;
	uint64_t seed = o->seed;

	for (int i = 0; i < 4; i++)
		m->rng[i] = splitmix64(&seed);
	return 0;
}

/* The planar model, and the output this file keeps for both: channels, tacho, noise. */
static int build_planar(struct gw_model *m, const struct gw_config *cfg,
			const struct gw_sim_opts *o, char err[GW_ERR_MAX])
{
	const enum gw_condition e = o->condition;
	struct gw_planar_params defaults;
	const struct gw_planar_params *pp = o->planar;
	struct gw_planar_opts po = {
		.spall_severity = (e == GW_COND_SPALL || e == GW_COND_COMBINED) ? o->spall_severity : 0,
		.crack_severity = (e == GW_COND_CRACK || e == GW_COND_COMBINED) ? o->crack_severity : 0,
		.flank = o->spall_flank,
		.load_nm = isnan(o->load_nm) ? cfg->model.load_nm : o->load_nm,
		.rate_hz = o->rate_hz, .profile = o->profile,
	};
	int r;

	if (!pp) {
		gw_planar_params_default(&defaults);
		pp = &defaults;
	}
	r = gw_planar_new(cfg, pp, &po, &m->planar, err);
	if (r < 0)
		return r;
	m->pl_buf = malloc(PL_BLOCK * (cfg->n_sensors ? cfg->n_sensors : 1) * sizeof *m->pl_buf);
	if (!m->pl_buf)
		return -ENOMEM;
	if ((r = build_kinematics(m, &cfg->gearbox, o)) < 0 || (r = build_channels(m, cfg, err)) < 0)
		return r;
	m->n_sensors = cfg->n_sensors;
	m->dt_out = 1.0 / o->rate_hz;
	for (size_t k = 0; k < cfg->n_sensors; k++) {
		m->volts_per_mps2[k] = cfg->sensor[k].sensitivity_mv_per_g * 1e-3 / G_MPS2;
		m->noise_v[k] = o->noise_g * cfg->sensor[k].sensitivity_mv_per_g * 1e-3;
	}
	m->tacho_ppr = cfg->tacho.pulses_per_rev;
	m->tacho_carrier = cfg->tacho.shaft == GW_SHAFT_CARRIER;
	uint64_t seed = o->seed;

	for (int i = 0; i < 4; i++)
		m->rng[i] = splitmix64(&seed);
	return 0;
}

int gw_model_new(const struct gw_config *cfg, const struct gw_sim_opts *o,
		 struct gw_model **out, char err[GW_ERR_MAX])
{
	struct gw_model *m;
	struct gw_contact contact;
	struct geometry geo;
	int r;

	err[0] = '\0';
	*out = NULL;
	r = check_rig(cfg, o, &contact, err);
	if (r < 0)
		return r;
	m = calloc(1, sizeof *m);
	if (!m)
		return -ENOMEM;
	m->np = cfg->gearbox.n_planets;
	if (o->model == GW_MODEL_PLANAR) {
		r = build_planar(m, cfg, o, err);
		if (r < 0)
			goto fail;
		*out = m;
		return 0;
	}
	m->n = 2 * (size_t)(3 + m->np);
	geo = geometry_of(&cfg->gearbox, &contact);
	if ((r = alloc_matrices(m, err)) < 0 ||
	    (r = build_mesh_stiffness(m, cfg, o, err)) < 0)
		goto fail;
	build_bodies(m, &cfg->model, &geo);
	if ((r = build_stiffness_damping(m, &cfg->model, &geo)) < 0 ||
	    (r = build_load(m, &cfg->model, o, &geo, err)) < 0 ||
	    (r = build_solver(m, cfg, o, err)) < 0 ||
	    (r = build_kinematics(m, &cfg->gearbox, o)) < 0 ||
	    (r = build_initial_state(m, err)) < 0 ||
	    (r = build_sensors(m, cfg, o, err)) < 0)
		goto fail;
	*out = m;
	return 0;
fail:
	if (!err[0])
		snprintf(err, GW_ERR_MAX, "cannot build the model: %s", strerror(-r));
	gw_model_free(m);
	return r;
}

void gw_model_free(struct gw_model *m)
{
	if (!m)
		return;
	gw_planar_free(m->planar);
	free(m->pl_buf);
	free(m->kc);
	free(m->kmean);
	free(m->c);
	free(m->work);
	free(m->work2);
	free(m->slot);
	free(m->slot_l);
	free(m);
}

size_t gw_model_channels(const struct gw_model *m)
{
	return m->n_channels;
}

double gw_model_time_s(const struct gw_model *m)
{
	return (double)m->frame * m->dt_out;
}

double gw_model_step_s(const struct gw_model *m)
{
	if (m->planar)
		return gw_planar_step_s(m->planar);
	return m->nm.dt;
}

int gw_model_substeps(const struct gw_model *m)
{
	if (m->planar)
		return 1; /* one step per gw_planar_ratio() output samples */
	return m->n_sub;
}

double gw_model_max_mode_hz(const struct gw_model *m)
{
	if (m->planar)
		return gw_planar_max_mode_hz(m->planar);
	return m->max_mode_hz;
}

size_t gw_model_factorisations(const struct gw_model *m)
{
	if (m->planar)
		return gw_planar_factorisations(m->planar);
	return m->cache_misses;
}

size_t gw_model_dof(const struct gw_model *m)
{
	if (m->planar)
		return gw_planar_dof(m->planar);
	return m->n;
}

const char *gw_model_dof_name(const struct gw_model *m, size_t i)
{
	if (m->planar)
		return gw_planar_dof_name(m->planar, i);
	return i < m->n ? m->names[i] : "?";
}

int gw_model_static(const struct gw_model *m, double *q)
{
	if (m->planar)
		return gw_planar_static(m->planar, q);
	const size_t n = m->n;
	double *l = malloc(n * n * sizeof *l);
	int r;

	if (!l)
		return -ENOMEM;
	r = gw_chol_factor(m->kmean, l, n);
	if (r == 0) {
		memcpy(q, m->f, n * sizeof *q);
		for (int s = 0; s < 2; s++)
			for (int j = 0; j < 2 * m->np; j++)
				add_offset_load(q, &m->mesh[s][j], gw_tvms_mean(&m->tvms, j >= m->np));
		gw_chol_solve(l, q, n);
	}
	free(l);
	return r;
}

void gw_model_mesh_deflections(const struct gw_model *m, const double *q, int stage,
			       double *d_sun, double *d_ring)
{
	if (m->planar) {
		gw_planar_mesh_deflections(m->planar, q, stage, d_sun, d_ring);
		return;
	}
	for (int p = 0; p < m->np; p++) {
		d_sun[p] = deflection(&m->mesh[stage][p], q);
		d_ring[p] = deflection(&m->mesh[stage][m->np + p], q);
	}
}

void gw_model_tvms(const struct gw_model *m, double t_s, double *k)
{
	if (m->planar) {
		gw_planar_tvms_at(m->planar, t_s, k);
		return;
	}
	uint8_t code[2 * MAX_PLANETS];
	const double phi = m->zr * gw_profile_revs(m->profile, t_s, NULL) * m->carrier_per_input;
	const int np = m->np;

	gw_tvms_codes(&m->tvms, phi, code);
	for (int j = 0; j < 2 * np; j++) {
		k[j] = m->k_code[j >= np][code[j]];
		k[2 * np + j] = m->k_code[j >= np][code[j] & GW_TVMS_DOUBLE];
	}
}

struct gw_planar *gw_model_planar(const struct gw_model *m)
{
	return m->planar;
}

void gw_model_state(const struct gw_model *m, double *q, double *v, double *a)
{
	if (m->planar) {
		gw_planar_state(m->planar, q, v, a);
		return;
	}
	if (q)
		memcpy(q, m->q, m->n * sizeof *q);
	if (v)
		memcpy(v, m->v, m->n * sizeof *v);
	if (a)
		memcpy(a, m->a, m->n * sizeof *a);
}

/* floor(x), inline: the baseline x86-64 has no rounding instruction, and libm's floor is a call
 * per tacho sample. Exact where |x| < 2^52 (the conversion truncates toward zero). */
static inline double floor_inline(double x)
{
	if (!(fabs(x) < 0x1p52))
		return floor(x);
	const double t = (double)(int64_t)x;

	return t > x ? t - 1.0 : t;
}

/* min(d, TACHO_DUTY) as fmin gives it (a NaN d gives the duty), without the call */
static inline double min_duty(double d)
{
	return d < TACHO_DUTY ? d : TACHO_DUTY;
}

/* Fraction of [x0, x1] (pulse-phase units) in which frac(x) < duty. */
static double high_fraction(double x0, double x1)
{
	if (!(x1 > x0))
		return x0 - floor_inline(x0) < TACHO_DUTY ? 1.0 : 0.0;
	const double fl1 = floor_inline(x1), fl0 = floor_inline(x0);
	const double f1 = fl1 * TACHO_DUTY + min_duty(x1 - fl1);
	const double f0 = fl0 * TACHO_DUTY + min_duty(x0 - fl0);

	return (f1 - f0) / (x1 - x0);
}

/* Step states over (t - dt, t]: where a mesh changed state, the fraction of the step it spent
 * in its new state, from the codes at SWITCH_LEVELS points inside the step. */
static void step_states(struct gw_model *m, const uint8_t *code, double t, size_t cursor,
			step_state *st)
{
	const int nm = 2 * m->np;

	int count[2 * MAX_PLANETS] = { 0 };
	const double dt = m->nm.dt;

	for (int i = 0; i < SWITCH_LEVELS; i++) {
		uint8_t sub[2 * MAX_PLANETS];
		const double ts = t - dt + (i + 0.5) * dt / SWITCH_LEVELS;
		const double phi = m->zr * m->carrier_per_input *
			gw_profile_revs(m->profile, ts, &cursor);

		gw_tvms_codes(&m->tvms, phi, sub);
		for (int j = 0; j < nm; j++)
			count[j] += sub[j] == code[j];
	}
	for (int j = 0; j < nm; j++)
		st[j] = code[j] == m->code_prev[j] ? STEP_STATE(code[j], code[j], SWITCH_LEVELS)
						    : STEP_STATE(m->code_prev[j], code[j], count[j]);
}

static int substep(struct gw_model *m, double t)
{
	uint8_t code[2 * MAX_PLANETS];
	step_state st[2 * MAX_PLANETS];
	const size_t cursor = m->cursor;
	const double crev = carrier_revs(m, t);
	const int np = m->np;
	const size_t ir = idx(m, 0, B_RING);

	const uint64_t key = gw_tvms_codes(&m->tvms, m->zr * crev, code);
	const bool same = np <= 10 ? key == m->key_prev
				   : memcmp(code, m->code_prev, 2 * (size_t)np) == 0;
	const double *inv;

	/* most steps repeat the last one's states: skip the lookup */
	if (same && m->steady_inv) {
		steady_states(m, code, st);
		inv = m->steady_inv;
	} else {
		if (same)
			steady_states(m, code, st);
		else
			step_states(m, code, t, cursor, st);
		inv = keff_inverse(m, st);
		m->steady_inv = same ? inv : NULL;
	}
	memcpy(m->code_prev, code, 2 * (size_t)np);
	m->key_prev = key;
	if (!inv)
		return -ERANGE;
	const double *f = m->f;

	if (m->has_offset) {
		memcpy(m->f_step, m->f, m->n * sizeof *m->f_step);
		for (int j = 0; j < 2 * np; j++)
			if (m->mesh[0][j].offset_m != 0)
				add_offset_load(m->f_step, &m->mesh[0][j], step_stiffness(m, 0, j, st[j]));
		f = m->f_step;
	}
	gw_newmark_step_csr(&m->nm, inv, m->m_diag, &m->c_csr, f, m->q, m->v, m->a, m->n);

	double force[MAX_PLANETS];

	for (int p = 0; p < np; p++)
		force[p] = (step_stiffness(m, 0, np + p, st[np + p]) *
			    deflection(&m->mesh[0][np + p], m->q) - m->f_ring_static[p]) /
			   m->m_ring_local;
	const double global = m->global_gain * m->a[ir];

	for (size_t k = 0; k < m->n_sensors; k++) {
		double x = 0;

		for (int p = 0; p < np; p++)
			x += m->win[k][p] * force[p];
		m->sensor_out[k] = gw_path_aa_step(&m->path[k], global + m->pp_gain * x);
	}
	return 0;
}

/* The windows move with the carrier (a few Hz): evaluating them once per output frame, at
 * its middle, is exact to far below the model's other approximations. */
static void update_windows(struct gw_model *m, double t_mid)
{
	const double theta_c = 2.0 * M_PI * carrier_revs(m, t_mid);

	for (size_t k = 0; k < m->n_sensors; k++)
		for (int p = 0; p < m->np; p++)
			m->win[k][p] = window_at(m, theta_c + 2.0 * M_PI * p / m->np -
						    m->sensor_angle_rad[k]);
}

/* The planar model's accelerations, with the tacho and noise of the torsional path. */
/* One output frame at t from the sensors' accelerations (m/s^2): volts with the noise, the
 * tacho pulse train; -ERANGE when the model diverged. */
static inline __attribute__((always_inline)) int emit_frame(struct gw_model *m, double t,
							     const double *accel, float *fr)
{
	double x_tacho = 0;

	if (m->tacho_ppr > 0) {
		const double revs = m->tacho_carrier ? carrier_revs(m, t)
						     : gw_profile_revs(m->profile, t, &m->cursor);

		x_tacho = revs * m->tacho_ppr;
	}
	for (size_t ch = 0; ch < m->n_channels; ch++) {
		const struct channel *c = &m->channel[ch];
		double v = 0;

		if (c->kind == CH_ACCEL) {
			const int k = c->sensor;

			v = accel[k] * m->volts_per_mps2[k];
			if (m->noise_v[k] > 0)
				v += m->noise_v[k] * gaussian(m);
			if (!isfinite(v))
				return -ERANGE;
		} else if (c->kind == CH_TACHO) {
			v = 5.0 * high_fraction(m->frame ? m->tacho_prev_x : x_tacho, x_tacho);
		}
		fr[ch] = (float)v;
	}
	m->tacho_prev_x = x_tacho;
	return 0;
}

static int run_planar(struct gw_model *m, float *out, size_t frames)
{
	const size_t ns = m->n_sensors;

	for (size_t done = 0; done < frames;) {
		const size_t n = frames - done < PL_BLOCK ? frames - done : PL_BLOCK;
		const int r = gw_planar_run(m->planar, m->pl_buf, n);

		if (r < 0)
			return r;
		for (size_t f = 0; f < n; f++, m->frame++) {
			const double t = (double)m->frame * m->dt_out;

			if (emit_frame(m, t, m->pl_buf + f * ns, out + (done + f) * m->n_channels) < 0)
				return -ERANGE;
		}
		done += n;
	}
	return 0;
}

int gw_model_run(struct gw_model *m, float *out, size_t frames)
{
	if (m->planar)
		return run_planar(m, out, frames);
	const double dt = m->nm.dt;

	for (size_t f = 0; f < frames; f++, m->frame++) {
		const double t = (double)m->frame * m->dt_out;

		if (m->frame > 0) {
			update_windows(m, t - 0.5 * m->dt_out);
			for (int s = m->n_sub - 1; s >= 0; s--) {
				const int r = substep(m, t - s * dt);

				if (r < 0)
					return r;
			}
			for (size_t k = 0; k < m->n_sensors; k++)
				m->sensor_out[k] = gw_path_modes_step(&m->path[k], m->sensor_out[k]);
		}
		if (emit_frame(m, t, m->sensor_out, out + f * m->n_channels) < 0)
			return -ERANGE;
	}
	return 0;
}
