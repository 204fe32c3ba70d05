#include "planar.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "linalg.h"

#define MAX_HALF_TAPS 32
#define MAX_SPAN 512               /* history half-length, integration steps */
#define MAX_RATIO 64
#define NMESH (2 * GW_PLANAR_MAX_PLANETS) /* per stage */

enum { B_CARRIER, B_RING, B_SUN, B_PLANET };

/* Pairs of doubles in the baseline's 16-byte vectors: the per-step sums over modes, meshes and
 * interpolation taps run two at a time, each lane adding in the order a scalar loop would, so
 * that the results are the same to the bit (no fused multiply-add: the Makefile's
 * -ffp-contract=off). */
typedef double v2df __attribute__((vector_size(16)));

static inline v2df ld2(const double *x)
{
	v2df v;

	memcpy(&v, x, sizeof v);
	return v;
}

static inline void st2(double *x, v2df v)
{
	memcpy(x, &v, sizeof v);
}

/* the same at an even index of a 16-byte aligned array (VA below): an operand of the
 * multiplication itself, no separate load */
static inline v2df ld2a(const double *x)
{
	return ld2(__builtin_assume_aligned(x, 16));
}

static inline void st2a(double *x, v2df v)
{
	st2(__builtin_assume_aligned(x, 16), v);
}

#define VA __attribute__((aligned(16)))

/* the test ring's outputs in vector lanes: x, y, u accelerations, then each test planet's ring
 * mesh deflection */
#define RING_LANES (3 + GW_PLANAR_MAX_PLANETS + 1)
_Static_assert(RING_LANES % 2 == 0 && GW_PLANAR_MAX_DOF % 2 == 0 && NMESH % 2 == 0,
	       "rows of whole pairs, each 16-byte aligned");

/* ---------------------------------------------------------------- parameters */

void gw_planar_params_default(struct gw_planar_params *p)
{
	*p = (struct gw_planar_params){
		.sun_mass_kg = 0.56, .ring_mass_kg = 4.2, .carrier_mass_kg = 3.7, .arm_mass_kg = 5.0,
		.k_sun_bearing = 1.01e7, .k_carrier_bearing = 2.94e7, .k_planet_bearing = 1.32e9,
		.k_ring_test = 5.4e7, .k_ring_reaction = 2.5e7, .k_hub_radial = 1e9,
		.rayleigh_alpha_per_s = 60, .rayleigh_beta_s = 6e-6,
		.centre_distance_mm = 0, .stage_phase_cycles = 0, .mesh_ramp_cycles = 0.1,
		.steps_per_mode_period = 4, .max_kept_mode_hz = 3200, .resample_half_taps = 8,
		.sensor_axis_radial = 0, .sensor_radius_mm = 165,
		.window_kappa = 3, .window_floor = 0.05,
		.path_asymmetry = { 0.03, -0.02, 0.0 },
		.local_mass_kg = 1.4, .local_hz = 3000, .local_damping = 0.05,
		.planet1_pin_error_um = 0,
	};
}

struct pkey {
	const char *name;
	size_t off;
	double lo, hi;
	int kind; /* 0 double, 1 int, 2 axis word, 3 list of doubles */
};

#define PK(f) offsetof(struct gw_planar_params, f)
static const struct pkey pkeys[] = {
	{ "sun_mass_kg", PK(sun_mass_kg), 1e-3, 1e3, 0 },
	{ "ring_mass_kg", PK(ring_mass_kg), 1e-3, 1e4, 0 },
	{ "carrier_mass_kg", PK(carrier_mass_kg), 1e-3, 1e4, 0 },
	{ "arm_mass_kg", PK(arm_mass_kg), 0, 1e4, 0 },
	{ "k_sun_bearing_n_per_m", PK(k_sun_bearing), 1e4, 1e12, 0 },
	{ "k_carrier_bearing_n_per_m", PK(k_carrier_bearing), 1e4, 1e12, 0 },
	{ "k_planet_bearing_n_per_m", PK(k_planet_bearing), 1e4, 1e12, 0 },
	{ "k_ring_test_n_per_m", PK(k_ring_test), 1e4, 1e12, 0 },
	{ "k_ring_reaction_n_per_m", PK(k_ring_reaction), 1e4, 1e12, 0 },
	{ "k_hub_radial_n_per_m", PK(k_hub_radial), 0, 1e12, 0 },
	{ "rayleigh_alpha_per_s", PK(rayleigh_alpha_per_s), 0, 1e4, 0 },
	{ "rayleigh_beta_s", PK(rayleigh_beta_s), 0, 1e-2, 0 },
	{ "centre_distance_mm", PK(centre_distance_mm), 0, 1e4, 0 },
	{ "stage_phase_cycles", PK(stage_phase_cycles), 0, 1, 0 },
	{ "mesh_ramp_cycles", PK(mesh_ramp_cycles), 0.01, 0.5, 0 },
	{ "steps_per_mode_period", PK(steps_per_mode_period), 2, 1000, 0 },
	{ "max_kept_mode_hz", PK(max_kept_mode_hz), 10, 1e6, 0 },
	{ "resample_half_taps", PK(resample_half_taps), 2, MAX_HALF_TAPS, 1 },
	{ "sensor_axis", PK(sensor_axis_radial), 0, 1, 2 },
	{ "sensor_radius_mm", PK(sensor_radius_mm), 1, 1e4, 0 },
	{ "window_kappa", PK(window_kappa), 0, 100, 0 },
	{ "window_floor", PK(window_floor), 0, 1, 0 },
	{ "path_asymmetry", PK(path_asymmetry), -0.5, 0.5, 3 },
	{ "local_mass_kg", PK(local_mass_kg), 1e-3, 1e4, 0 },
	{ "local_hz", PK(local_hz), 10, 1e6, 0 },
	{ "local_damping", PK(local_damping), 1e-4, 1, 0 },
	{ "planet1_pin_error_um", PK(planet1_pin_error_um), -100, 100, 0 },
	{ "pin_error_um", PK(pin_error_um), -100, 100, 3 },
};

static char *trim(char *s)
{
	while (isspace((unsigned char)*s))
		s++;
	char *e = s + strlen(s);

	while (e > s && isspace((unsigned char)e[-1]))
		*--e = '\0';
	return s;
}

static int parse_num(const char *s, double *v)
{
	char *end;

	*v = strtod(s, &end);
	return end != s && *trim(end) == '\0' && isfinite(*v) ? 0 : -EINVAL;
}

static int set_key(struct gw_planar_params *p, const struct pkey *k, char *val,
		   char err[GW_ERR_MAX], const char *path, int line)
{
	char *f = (char *)p + k->off;
	double v;

	if (k->kind == 2) {
		if (strcmp(val, "tangential") != 0 && strcmp(val, "radial") != 0) {
			snprintf(err, GW_ERR_MAX, "%.300s:%d: %s: expected tangential or radial, got '%.60s'",
				 path, line, k->name, val);
			return -EINVAL;
		}
		*(int *)(void *)f = strcmp(val, "radial") == 0;
		return 0;
	}
	if (k->kind == 3) {
		double *list = (double *)(void *)f;
		int n = 0;

		for (char *save = NULL, *tok = strtok_r(val, " ,\t", &save); tok;
		     tok = strtok_r(NULL, " ,\t", &save)) {
			if (n >= GW_PLANAR_MAX_PLANETS || parse_num(tok, &v) < 0 || v < k->lo ||
			    v > k->hi) {
				snprintf(err, GW_ERR_MAX, "%.300s:%d: %s: expected up to %d numbers in "
					 "[%g, %g], got '%.60s'", path, line, k->name,
					 GW_PLANAR_MAX_PLANETS, k->lo, k->hi, tok);
				return -EINVAL;
			}
			list[n++] = v;
		}
		for (; n < GW_PLANAR_MAX_PLANETS; n++)
			list[n] = 0;
		return 0;
	}
	if (parse_num(val, &v) < 0 || v < k->lo || v > k->hi || (k->kind == 1 && v != floor(v))) {
		snprintf(err, GW_ERR_MAX, "%.300s:%d: %s: expected %s in [%g, %g], got '%.60s'", path,
			 line, k->name, k->kind == 1 ? "an integer" : "a number", k->lo, k->hi, val);
		return -EINVAL;
	}
	if (k->kind == 1)
		*(int *)(void *)f = (int)v;
	else
		*(double *)(void *)f = v;
	return 0;
}

int gw_planar_params_load(const char *path, struct gw_planar_params *p, char err[GW_ERR_MAX])
{
	FILE *f = fopen(path, "re");
	char buf[1024];
	int line = 0, r = 0;
	bool in_section = false, seen = false;

	if (!f) {
		r = -errno;
		snprintf(err, GW_ERR_MAX, "%.300s: cannot open: %s", path, strerror(errno));
		return r;
	}
	while (fgets(buf, sizeof buf, f)) {
		line++;
		char *s = trim(buf);

		if (!*s || *s == ';' || *s == '#')
			continue;
		if (*s == '[') {
			in_section = strcmp(s, "[planar]") == 0;
			seen |= in_section;
			continue;
		}
		char *eq = strchr(s, '=');

		if (!eq) {
			snprintf(err, GW_ERR_MAX, "%.300s:%d: expected key = value", path, line);
			r = -EINVAL;
			break;
		}
		if (!in_section)
			continue;
		*eq = '\0';
		char *key = trim(s), *val = trim(eq + 1), *c = strchr(val, ';');

		if (c)
			*c = '\0';
		val = trim(val);
		size_t i;

		for (i = 0; i < sizeof pkeys / sizeof pkeys[0]; i++)
			if (strcmp(pkeys[i].name, key) == 0)
				break;
		if (i == sizeof pkeys / sizeof pkeys[0]) {
			snprintf(err, GW_ERR_MAX, "%.300s:%d: unknown key '%.60s' in [planar]", path, line, key);
			r = -EINVAL;
			break;
		}
		r = set_key(p, &pkeys[i], val, err, path, line);
		if (r < 0)
			break;
	}
	fclose(f);
	if (r == 0 && !seen) {
		snprintf(err, GW_ERR_MAX, "%.300s: no [planar] section", path);
		r = -EINVAL;
	}
	if (r == 0)
		snprintf(p->path, sizeof p->path, "%s", path);
	return r;
}

int gw_planar_params_for(const char *config_path, const char *explicit_path,
			 struct gw_planar_params *p, char err[GW_ERR_MAX])
{
	char path[4096];
	const char *slash = config_path ? strrchr(config_path, '/') : NULL;

	gw_planar_params_default(p);
	if (explicit_path)
		return gw_planar_params_load(explicit_path, p, err);
	if (slash)
		snprintf(path, sizeof path, "%.*s/model-planar.conf", (int)(slash - config_path),
			 config_path);
	else
		snprintf(path, sizeof path, "model-planar.conf");
	FILE *f = fopen(path, "re");

	if (!f)
		return 0;
	fclose(f);
	return gw_planar_params_load(path, p, err);
}

/* ---------------------------------------------------------------- geometry */

static double involute(double a)
{
	return tan(a) - a;
}

int gw_planar_geometry(const struct gw_gearbox *g, double centre_mm,
		       struct gw_planar_geometry *out, char err[GW_ERR_MAX])
{
	const double m = g->module_mm * 1e-3, alpha = g->pressure_angle_deg * M_PI / 180.0;
	const double rb_s = m * g->zs / 2 * cos(alpha), rb_p = m * g->zp / 2 * cos(alpha);
	const double rb_r = m * g->zr / 2 * cos(alpha), pb = M_PI * m * cos(alpha);
	/* default: midway between the two standard centre distances */
	const double a_use = centre_mm > 0 ? centre_mm * 1e-3
					   : m * ((g->zs + g->zp) / 2.0 + (g->zr - g->zp) / 2.0) / 2.0;

	if (!(a_use > rb_s + rb_p) || !(a_use > rb_r - rb_p)) {
		snprintf(err, GW_ERR_MAX, "centre distance %.3f mm is below the base radii' sum (%.3f mm) "
			 "or difference (%.3f mm)", a_use * 1e3, (rb_s + rb_p) * 1e3, (rb_r - rb_p) * 1e3);
		return -EINVAL;
	}
	struct gw_planar_geometry o = { .a_m = a_use, .rb_s = rb_s, .rb_p = rb_p, .rb_r = rb_r };

	o.alpha_s = acos((rb_s + rb_p) / a_use);
	o.alpha_r = acos((rb_r - rb_p) / a_use);
	/* inv a' = inv a + 2 tan a (x1 +/- x2) / (z1 +/- z2), the planet unshifted */
	o.shift_sun = (involute(o.alpha_s) - involute(alpha)) * (g->zs + g->zp) / (2.0 * tan(alpha));
	o.shift_ring = (involute(o.alpha_r) - involute(alpha)) * (g->zr - g->zp) / (2.0 * tan(alpha));
	const double ha = g->addendum_coeff;
	const double ra_s = m * (g->zs / 2.0 + ha + o.shift_sun), ra_p = m * (g->zp / 2.0 + ha);
	const double ra_r = m * (g->zr / 2.0 - ha + o.shift_ring);

	if (!(ra_r > rb_r)) {
		snprintf(err, GW_ERR_MAX, "the ring's tip circle falls inside its base circle");
		return -EINVAL;
	}
	o.eps_sp = (sqrt(ra_s * ra_s - rb_s * rb_s) + sqrt(ra_p * ra_p - rb_p * rb_p) -
		    a_use * sin(o.alpha_s)) / pb;
	o.eps_rp = (sqrt(ra_p * ra_p - rb_p * rb_p) - sqrt(ra_r * ra_r - rb_r * rb_r) +
		    a_use * sin(o.alpha_r)) / pb;
	/* the sun drives: a pair engages where the planet's tip circle cuts the line of action;
	 * in the ring mesh the planet drives the ring (relative to the carrier): at the ring's tip */
	o.pitch_sp = (sqrt(ra_p * ra_p - rb_p * rb_p) - rb_p * tan(o.alpha_s)) / pb;
	o.pitch_rp = (rb_r * tan(o.alpha_r) - sqrt(ra_r * ra_r - rb_r * rb_r)) / pb;
	/* The planet's two pitch points are diametrically opposite; the sun contact is on one flank,
	 * the ring contact on the other. A flank crosses the sun pitch point, and the next flank of
	 * the other side crosses the ring pitch point Zp / 2 + Zp (tau_s + tau_r) / (4 pi) teeth
	 * later, tau the tooth's angular thickness at each operating pitch radius (Parker & Lin
	 * 2004 state the same through the tooth thickness and the parity of Zp). */
	const double tau0 = M_PI / g->zp + 2.0 * involute(alpha);
	const double tau_s = tau0 - 2.0 * involute(o.alpha_s), tau_r = tau0 - 2.0 * involute(o.alpha_r);
	const double delta = g->zp / 2.0 + g->zp * (tau_s + tau_r) / (4.0 * M_PI);
	double ph = o.pitch_rp - o.pitch_sp - delta;

	o.ring_sun_phase = ph - floor(ph);
	if (!(o.eps_sp >= 1.0 && o.eps_sp < 2.0 && o.eps_rp >= 1.0 && o.eps_rp < 2.0)) {
		snprintf(err, GW_ERR_MAX, "contact ratios %.3f (sun-planet) and %.3f (ring-planet) at "
			 "%.3f mm: the square-wave mesh stiffness needs [1, 2)", o.eps_sp, o.eps_rp,
			 a_use * 1e3);
		return -EINVAL;
	}
	*out = o;
	return 0;
}

/* ---------------------------------------------------------------- the model */

struct vspring {
	int n;
	int idx[6];
	double c[6];
};

/* A window [a, b) of a periodic count (period T) with smooth edges w wide (0..1); its ramps'
 * ends computed once, not at every step. */
struct pwin {
	double a, b, w, period;
	double a_lo, a_hi, b_lo, b_hi; /* a -+ w / 2, b -+ w / 2 */
	/* where a step [y, y + d) of the reduced count lies wholly inside (value 1) or outside
	 * (0, after the window and before it), with a margin far above the rounding of y + d:
	 * there every comparison of the full evaluation is decided, and its value is exactly 1
	 * or 0 (soft_window's short cut; empty intervals when the window is too long for it) */
	double in_lo, in_hi, after_lo, after_hi, before_lo, before_hi;
};

struct gw_planar {
	size_t n, npb;                       /* DOF, per stage */
	int np;
	char names[GW_PLANAR_MAX_DOF][28];
	double m_diag[GW_PLANAR_MAX_DOF];
	double *kc, *kmean;
	double f[GW_PLANAR_MAX_DOF];         /* the load */
	double q_static[GW_PLANAR_MAX_DOF];
	struct vspring mesh[2][NMESH];       /* [stage][sun meshes, ring meshes] */
	double d_static[2][NMESH];           /* static mesh deflections at mean stiffness */
	double k_mean[2];                    /* sun, ring */
	double k_now[2 * NMESH] VA;          /* every mesh's stiffness at the last step */
	double k_bar[2 * NMESH] VA, d_bar[2 * NMESH] VA; /* each mesh's k_mean, d_static */
	struct gw_tvms tvms;
	struct gw_planar_geometry geo;
	double ramp;                         /* engagement ramp, mesh cycles */
	struct pwin win_sun, win_ring, win_crack, win_spall_sun, win_spall_ring;
	double crev_half;                    /* carrier revolutions half a step after the last */
	double stage_phase;
	double dt;                           /* integration step */
	/* modal form (docs/theory.md §4): q = sum_i phi_i eta_i, phi mass-normalised at K_mean */
	size_t nk;                           /* kept modes: integrated exactly; the rest static */
	double *phi;                         /* n x n, column i mode i */
	double om[GW_PLANAR_MAX_DOF], zw2[GW_PLANAR_MAX_DOF] VA; /* omega_i, 2 zeta_i omega_i */
	double om2[GW_PLANAR_MAX_DOF] VA;    /* omega_i^2 */
	/* per kept mode i, ex[c][i]: E11 (c = 0..3), E12 (4, 5), E13 / dt (6, 7); mode-minor, as
	 * bmt, so that the per-step loops over the modes run in pairs of modes */
	double ex[8][GW_PLANAR_MAX_DOF] VA;
	double *bm;                          /* n x 4N: B_ij = phi_i' v_j */
	double bmt[4 * GW_PLANAR_MAX_PLANETS][GW_PLANAR_MAX_DOF] VA; /* its transpose */
	double p0[GW_PLANAR_MAX_DOF] VA;     /* phi_i' f */
	double pm[GW_PLANAR_MAX_DOF] VA;     /* modal forces at the last step */
	double eta[GW_PLANAR_MAX_DOF] VA, deta[GW_PLANAR_MAX_DOF] VA, ddeta[GW_PLANAR_MAX_DOF] VA;
	double g_now[2 * NMESH] VA;          /* every mesh's excitation, N */
	double ring_phi[3][GW_PLANAR_MAX_DOF]; /* rows of phi: test ring x, y, u */
	double s_ring[GW_PLANAR_MAX_PLANETS][2 * NMESH]; /* the static modes' share of the */
	double c_ring[GW_PLANAR_MAX_PLANETS];             /* test ring mesh deflections */
	/* the same for all the ring's outputs at once, in RING_LANES: per kept mode i its rows of
	 * phi (x, y, u) and B (the test ring meshes), per mesh k the static share, and the
	 * constant */
	double ring_mode[GW_PLANAR_MAX_DOF][RING_LANES] VA;
	double ring_mesh[4 * GW_PLANAR_MAX_PLANETS][RING_LANES] VA;
	double ring_const[RING_LANES] VA;
	double carrier_per_input;
	int zr;
	const struct gw_profile *profile;
	size_t cursor;
	double max_mode_hz, kept_mode_hz;
	int ratio;                           /* output samples per step */
	double rate_hz;
	uint64_t step;                       /* steps done */
	uint64_t frame;                      /* frames emitted */
	uint64_t frame_base;                 /* frame / ratio */
	int frame_phase;                     /* frame % ratio */
	/* sensors */
	size_t n_sensors;
	double sensor_angle[GW_MAX_SENSORS];
	double sensor_cs[GW_MAX_SENSORS][2]; /* cos, sin of sensor_angle */
	double radius_ratio;                 /* sensor radius / ring base radius */
	bool radial;
	double kappa, floor_w, asym[GW_PLANAR_MAX_PLANETS];
	double psi_cs[GW_PLANAR_MAX_PLANETS][2]; /* cos, sin of planet j's angle psi_j */
	/* local housing oscillator, exact for a force linear over its step (the output period,
	 * or the integration step when decimating) */
	double lm, lw, lex_zeta_w, lex[8];
	double ly[GW_MAX_SENSORS], lv[GW_MAX_SENSORS], la[GW_MAX_SENSORS], lu[GW_MAX_SENSORS];
	/* band-limited interpolation */
	int half;                            /* H */
	int decim;                           /* integration steps per output sample, or 1 */
	int span;                            /* history half-length: H, or H x decim */
	double taps[MAX_RATIO][2 * MAX_HALF_TAPS];
	v2df taps2[MAX_RATIO][2 * MAX_HALF_TAPS]; /* each tap in both lanes */
	double taps_dec[2 * MAX_SPAN];
	/* sensor x[i - 2 span + 1 .. i], twice, each beside its windowed ring mesh force: one
	 * pass of the kernel interpolates both */
	double hist[GW_MAX_SENSORS][4 * MAX_SPAN][2] VA;
	int hpos;
};

static size_t dof(const struct gw_planar *p, int stage, int body, int k)
{
	return (size_t)stage * p->npb + 3u * (size_t)body + (size_t)k;
}

static void add_vspring(double *k, size_t n, const struct vspring *s, double kj)
{
	for (int a = 0; a < s->n; a++)
		for (int b = 0; b < s->n; b++)
			k[(size_t)s->idx[a] * n + (size_t)s->idx[b]] += kj * s->c[a] * s->c[b];
}

static double vdot(const struct vspring *s, const double *q)
{
	double d = 0;

	for (int a = 0; a < s->n; a++)
		d += s->c[a] * q[s->idx[a]];
	return d;
}

static void ground(double *k, size_t n, size_t i, double kij)
{
	k[i * n + i] += kij;
}

static void couple(double *k, size_t n, size_t i, size_t j, double kij)
{
	k[i * n + i] += kij;
	k[j * n + j] += kij;
	k[i * n + j] -= kij;
	k[j * n + i] -= kij;
}

static double carrier_revs(struct gw_planar *p, double t)
{
	return gw_profile_revs(p->profile, t, &p->cursor) * p->carrier_per_input;
}

static inline double fast_floor(double x)
{
	const double t = (double)(int64_t)x;

	return t > x ? t - 1.0 : t;
}

/* The integral from lo of the smooth step 3 s^2 - 2 s^3, s = (x - lo) / w in [0, 1]. */
static inline double step_integral(double x, double lo, double w)
{
	const double s = (x - lo) / w;

	return w * s * s * s * (1.0 - 0.5 * s);
}

/* The mean over [u, u + dx) of the unit smooth step centred on a, w wide (from lo = a - w / 2
 * to hi = a + w / 2): C1, so that its second derivative (the acceleration a compliant housing
 * feels) is bounded and grows with speed squared. */
static inline double ramp_mean(double u, double dx, double a, double lo, double hi, double w)
{
	if (u + dx <= lo)
		return 0.0;
	if (u >= hi)
		return 1.0;
	/* integral from -inf to x: 0, step_integral, x - a */
	const double x1 = u + dx;
	const double i1 = x1 >= hi ? x1 - a : step_integral(x1, lo, w);
	const double i0 = u <= lo ? 0.0 : step_integral(u, lo, w);

	return (i1 - i0) / dx;
}

static struct pwin pwin_make(double a, double b, double w, double period)
{
	const double margin = 1e-9;
	struct pwin win = { .a = a, .b = b, .w = w, .period = period,
			    .a_lo = a - 0.5 * w, .a_hi = a + 0.5 * w,
			    .b_lo = b - 0.5 * w, .b_hi = b + 0.5 * w,
			    .in_lo = INFINITY, .in_hi = -INFINITY, .after_lo = INFINITY,
			    .after_hi = -INFINITY, .before_lo = INFINITY, .before_hi = -INFINITY };

	/* the neighbouring periods' terms vanish everywhere: the window with its ramps ends
	 * before the next period starts (y + period >= b_hi), and is shorter than the period
	 * ((y - period) + d <= a_lo wherever the own term is flat) */
	if (win.b_hi <= period - margin && win.b_lo <= period + win.a_lo - margin &&
	    win.a_lo >= -period) {
		win.in_lo = win.a_hi + margin;
		win.in_hi = win.b_lo - margin;
		win.after_lo = win.b_hi + margin;
		win.after_hi = period + win.a_lo - margin;
		win.before_lo = -margin;
		win.before_hi = win.a_lo - margin;
	}
	return win;
}

/* One period's share of soft_window, the period's start u counts before the window's. */
static inline __attribute__((always_inline)) void window_term(const struct pwin *win, double u,
							      double d, double *s)
{
	if (u + d <= win->a_lo || u >= win->b_hi)
		return;
	*s += ramp_mean(u, d, win->a, win->a_lo, win->a_hi, win->w) -
	      ramp_mean(u, d, win->b, win->b_lo, win->b_hi, win->w);
}

/* The window averaged over the counts [x, x + dx) one step covers: a box filter in front of
 * the step's sampling, so that the edges do not alias into the band as point samples would. */
static inline __attribute__((always_inline)) double soft_window(const struct pwin *win,
								  double x, double dx)
{
	const double period = win->period;
	/* x / 1 and 1 * floor are exact: the mesh-cycle windows skip the division */
	const double y = period == 1.0 ? x - fast_floor(x) : x - period * fast_floor(x / period);
	const double d = dx > 1e-9 ? dx : 1e-9;
	double s = 0;

	if (y >= win->in_lo && y + d <= win->in_hi)
		return 1.0;
	if ((y >= win->after_lo && y + d <= win->after_hi) ||
	    (y >= win->before_lo && y + d <= win->before_hi))
		return 0.0;
	/* the window and its ramps lie in [-w, period + w): the neighbouring periods matter only
	 * near the ends */
	window_term(win, y + period, d, &s);
	window_term(win, y, d, &s);
	window_term(win, y - period, d, &s);
	return s;
}

/* The stiffness of every mesh at nominal mesh-cycle count phi: model/tvms.h's square waves
 * and defect windows, each edge a smooth step `ramp` cycles long (the engagement of a real
 * tooth pair is gradual: tip relief, and the contact's own width); [0, 2N) the test stage,
 * [2N, 4N) the reaction stage (shifted, no defect; in phase with the test stage, its windows
 * are the test stage's healthy ones). */
static void stiffness_at(const struct gw_planar *p, double phi, double dphi,
			 double *restrict k)
{
	const struct gw_tvms *t = &p->tvms;
	const int np = p->np;
	const bool in_phase = p->stage_phase == 0.0;
	const double ks0 = t->k_sp_min, ks1 = t->k_sp_max - t->k_sp_min;
	const double kr0 = t->k_rp_min, kr1 = t->k_rp_max - t->k_rp_min;
	const double ps1 = t->k_sp_max / 2 - t->k_sp_min, pr1 = t->k_rp_max / 2 - t->k_rp_min;
	const double crack = t->crack_loss, spall = t->spall_loss;

	for (int s = 0; s < (in_phase ? 1 : 2); s++) {
		const double ph = phi + (s ? p->stage_phase : 0.0);
		double *restrict ks_out = k + s * 2 * np, *restrict kr_out = ks_out + np;

		for (int j = 0; j < np; j++) {
			const double cs = ph - t->sun_offset[j], cr = ph + t->ring_offset[j] + t->ring_phase;
			const double ds = soft_window(&p->win_sun, cs, dphi);
			const double dr = soft_window(&p->win_ring, cr, dphi);
			double ks = ks0 + ds * ks1;
			double kr = kr0 + dr * kr1;

			if (s == 0) {
				const double pair_s = ks0 + ds * ps1, pair_r = kr0 + dr * pr1;
				double ls = 0, lr = 0;

				if (in_phase) {
					k[2 * np + j] = ks;
					k[3 * np + j] = kr;
				}
				if (crack > 0)
					ls += crack * soft_window(&p->win_crack, cs, dphi);
				if (j == 0 && spall > 0) {
					if (t->spall_meshes & 1u)
						ls += spall * soft_window(&p->win_spall_sun, cs, dphi);
					if (t->spall_meshes & 2u)
						lr += spall * soft_window(&p->win_spall_ring, cr - 0.5 * t->zp,
									  dphi);
				}
				/* fmin(1, l) for l >= 0 (a NaN gives 1 either way), without the call */
				ks -= pair_s * (ls < 1.0 ? ls : 1.0);
				kr -= pair_r * (lr < 1.0 ? lr : 1.0);
			}
			ks_out[j] = ks;
			kr_out[j] = kr;
		}
	}
}

static void names_and_masses(struct gw_planar *p, const struct gw_config *cfg,
			     const struct gw_planar_params *pp)
{
	static const char *const stage[2] = { "test", "reaction" };
	static const char *const xyu[3] = { "x", "y", "u" }, *const zeu[3] = { "zeta", "eta", "u" };
	const struct gw_model_cfg *mc = &cfg->model;
	const struct gw_planar_geometry *g = &p->geo;

	for (int s = 0; s < 2; s++) {
		for (int k = 0; k < 3; k++) {
			snprintf(p->names[dof(p, s, B_CARRIER, k)], 28, "%s.carrier.%s", stage[s], xyu[k]);
			snprintf(p->names[dof(p, s, B_RING, k)], 28, "%s.ring.%s", stage[s], xyu[k]);
			snprintf(p->names[dof(p, s, B_SUN, k)], 28, "%s.sun.%s", stage[s], xyu[k]);
			for (int n = 0; n < p->np; n++)
				snprintf(p->names[dof(p, s, B_PLANET + n, k)], 28, "%s.planet%d.%s", stage[s],
					 n + 1, zeu[k]);
		}
		const double ring_m = pp->ring_mass_kg + (s == 0 ? pp->arm_mass_kg : 0);

		p->m_diag[dof(p, s, B_CARRIER, 0)] = p->m_diag[dof(p, s, B_CARRIER, 1)] = pp->carrier_mass_kg;
		p->m_diag[dof(p, s, B_CARRIER, 2)] = mc->carrier_inertia_kgm2 / (g->a_m * g->a_m);
		p->m_diag[dof(p, s, B_RING, 0)] = p->m_diag[dof(p, s, B_RING, 1)] = ring_m;
		p->m_diag[dof(p, s, B_RING, 2)] = (mc->ring_inertia_kgm2 +
			(s == 0 ? mc->arm_inertia_kgm2 : 0)) / (g->rb_r * g->rb_r);
		p->m_diag[dof(p, s, B_SUN, 0)] = p->m_diag[dof(p, s, B_SUN, 1)] = pp->sun_mass_kg;
		p->m_diag[dof(p, s, B_SUN, 2)] = mc->sun_inertia_kgm2 / (g->rb_s * g->rb_s);
		for (int n = 0; n < p->np; n++) {
			p->m_diag[dof(p, s, B_PLANET + n, 0)] = mc->planet_mass_kg;
			p->m_diag[dof(p, s, B_PLANET + n, 1)] = mc->planet_mass_kg;
			p->m_diag[dof(p, s, B_PLANET + n, 2)] = mc->planet_inertia_kgm2 / (g->rb_p * g->rb_p);
		}
	}
}

/* The mesh vectors (Lin & Parker 1999) and K_c. */
static void springs(struct gw_planar *p, const struct gw_config *cfg,
		    const struct gw_planar_params *pp)
{
	const struct gw_model_cfg *mc = &cfg->model;
	const struct gw_planar_geometry *g = &p->geo;
	const size_t n = p->n;
	const double as = g->alpha_s, ar = g->alpha_r;

	for (int s = 0; s < 2; s++) {
		for (int j = 0; j < p->np; j++) {
			const double psi = 2.0 * M_PI * j / p->np;
			const int pl = B_PLANET + j;

			p->mesh[s][j] = (struct vspring){ 6,
				{ (int)dof(p, s, B_SUN, 0), (int)dof(p, s, B_SUN, 1), (int)dof(p, s, B_SUN, 2),
				  (int)dof(p, s, pl, 0), (int)dof(p, s, pl, 1), (int)dof(p, s, pl, 2) },
				{ -sin(psi - as), cos(psi - as), 1.0, -sin(as), -cos(as), 1.0 } };
			p->mesh[s][p->np + j] = (struct vspring){ 6,
				{ (int)dof(p, s, B_RING, 0), (int)dof(p, s, B_RING, 1), (int)dof(p, s, B_RING, 2),
				  (int)dof(p, s, pl, 0), (int)dof(p, s, pl, 1), (int)dof(p, s, pl, 2) },
				{ -sin(psi + ar), cos(psi + ar), 1.0, sin(ar), -cos(ar), -1.0 } };
			const struct vspring radial = { 3,
				{ (int)dof(p, s, B_CARRIER, 0), (int)dof(p, s, B_CARRIER, 1), (int)dof(p, s, pl, 0) },
				{ cos(psi), sin(psi), -1.0 } };
			const struct vspring tangential = { 4,
				{ (int)dof(p, s, B_CARRIER, 0), (int)dof(p, s, B_CARRIER, 1),
				  (int)dof(p, s, B_CARRIER, 2), (int)dof(p, s, pl, 1) },
				{ -sin(psi), cos(psi), 1.0, -1.0 } };

			add_vspring(p->kc, n, &radial, pp->k_planet_bearing);
			add_vspring(p->kc, n, &tangential, pp->k_planet_bearing);
			const double pin_um = s ? 0.0 : pp->pin_error_um[j] +
				(j == 0 ? pp->planet1_pin_error_um : 0.0);

			if (pin_um != 0) {
				/* the pin e ahead: the bearing's energy k (v q - e)^2 / 2 loads k e v */
				const double ke = pp->k_planet_bearing * pin_um * 1e-6;

				for (int a = 0; a < tangential.n; a++)
					p->f[tangential.idx[a]] += ke * tangential.c[a];
			}
		}
		for (int k = 0; k < 2; k++) {
			ground(p->kc, n, dof(p, s, B_CARRIER, k), pp->k_carrier_bearing);
			ground(p->kc, n, dof(p, s, B_SUN, k), pp->k_sun_bearing);
			ground(p->kc, n, dof(p, s, B_RING, k), s == 0 ? pp->k_ring_test : pp->k_ring_reaction);
		}
	}
	for (int k = 0; k < 2; k++)
		if (pp->k_hub_radial > 0)
			couple(p->kc, n, dof(p, 0, B_CARRIER, k), dof(p, 1, B_CARRIER, k), pp->k_hub_radial);
	couple(p->kc, n, dof(p, 0, B_SUN, 2), dof(p, 1, B_SUN, 2),
	       mc->sun_shaft_nm_per_rad / (g->rb_s * g->rb_s));
	couple(p->kc, n, dof(p, 0, B_CARRIER, 2), dof(p, 1, B_CARRIER, 2),
	       mc->carrier_hub_nm_per_rad / (g->a_m * g->a_m));
	ground(p->kc, n, dof(p, 1, B_RING, 2), mc->ring_support_reaction_nm_per_rad / (g->rb_r * g->rb_r));
	if (mc->ring_support_test_nm_per_rad > 0)
		ground(p->kc, n, dof(p, 0, B_RING, 2), mc->ring_support_test_nm_per_rad / (g->rb_r * g->rb_r));
	ground(p->kc, n, dof(p, 1, B_SUN, 2), mc->motor_coupling_nm_per_rad / (g->rb_s * g->rb_s));
}

static double blackman(double x) /* x in [-1, 1] */
{
	return 0.42 + 0.5 * cos(M_PI * x) + 0.08 * cos(2.0 * M_PI * x);
}

/* Windowed-sinc interpolation kernels, one per output phase r / R, unit gain at DC; cut-off
 * 0.45 of the integration rate (0.9 of its Nyquist). */
static void build_taps(struct gw_planar *p)
{
	const int h = p->half, r_n = p->ratio;
	const double fc = 0.9;

	for (int r = 0; r < r_n; r++) {
		double sum = 0;

		for (int j = -h + 1; j <= h; j++) {
			const double t = (double)r / r_n - j;
			const double x = fc * t;
			const double s = fabs(x) < 1e-12 ? 1.0 : sin(M_PI * x) / (M_PI * x);
			const double w = fabs(t) < h ? blackman(t / h) : 0.0;

			p->taps[r][j + h - 1] = s * w;
			sum += s * w;
		}
		for (int j = 0; j < 2 * h; j++) {
			p->taps[r][j] /= sum;
			p->taps2[r][j] = (v2df){ p->taps[r][j], p->taps[r][j] };
		}
	}
}


int gw_planar_modes(const struct gw_planar *p, double *hz, double *share)
{
	const size_t n = p->n;
	double *a = malloc(2 * n * n * sizeof *a), w[GW_PLANAR_MAX_DOF];
	int r = -ENOMEM;

	if (!a)
		return r;
	double *v = a + n * n;

	for (size_t i = 0; i < n; i++)
		for (size_t j = 0; j < n; j++)
			a[i * n + j] = p->kmean[i * n + j] / sqrt(p->m_diag[i] * p->m_diag[j]);
	r = gw_jacobi_eigen(a, w, v, n);
	if (r == 0)
		for (size_t j = 0; j < n; j++) {
			hz[j] = sqrt(fmax(w[j], 0.0)) / (2.0 * M_PI);
			if (!share)
				continue;
			double sum = 0;

			for (size_t i = 0; i < n; i++)
				sum += v[i * n + j] * v[i * n + j];
			for (size_t i = 0; i < n; i++)
				share[j * n + i] = v[i * n + j] * v[i * n + j] / sum;
		}
	free(a);
	return r;
}

/* exp(a) of a 4 x 4 matrix: scaling and squaring of its Taylor series. */
static void expm4(const double *a, double *e)
{
	double norm = 0, x[16], t[16], term[16];
	int sq = 0;

	for (int i = 0; i < 16; i++)
		norm = fmax(norm, fabs(a[i]));
	while (norm * 4 > 0.5) {
		norm /= 2;
		sq++;
	}
	const double sc = ldexp(1.0, -sq);

	for (int i = 0; i < 16; i++) {
		x[i] = a[i] * sc;
		e[i] = term[i] = (i % 5 == 0) ? 1.0 : 0.0;
	}
	for (int k = 1; k <= 18; k++) {
		for (int i = 0; i < 4; i++)
			for (int j = 0; j < 4; j++) {
				double v = 0;

				for (int l = 0; l < 4; l++)
					v += term[i * 4 + l] * x[l * 4 + j];
				t[i * 4 + j] = v / k;
			}
		for (int i = 0; i < 16; i++) {
			term[i] = t[i];
			e[i] += t[i];
		}
	}
	for (int s2 = 0; s2 < sq; s2++) {
		for (int i = 0; i < 4; i++)
			for (int j = 0; j < 4; j++) {
				double v = 0;

				for (int l = 0; l < 4; l++)
					v += e[i * 4 + l] * e[l * 4 + j];
				t[i * 4 + j] = v;
			}
		memcpy(e, t, sizeof t);
	}
}

/* The exact step of mode i under a force linear over the step (first-order hold): with
 * z = (eta, eta'), z' = F z + b u, u' = w, exp([F b 0; 0 0 1; 0 0 0] dt) gives
 * z1 = E11 z0 + E12 u0 + E13 (u1 - u0) / dt (Van Loan 1978). */
static void foh_matrix(double w, double c, double dt, double *ex)
{
	/* in (w eta, eta') the matrix is balanced (entries ~ w dt): few squarings, and the exact
	 * rotation of an undamped mode keeps its energy to rounding */
	const double a[16] = { 0, w * dt, 0, 0,
			       -w * dt, -c * dt, dt, 0,
			       0, 0, 0, dt,
			       0, 0, 0, 0 };
	double e[16];

	expm4(a, e);
	ex[0] = e[0];
	ex[1] = e[1] / w;
	ex[2] = e[4] * w;
	ex[3] = e[5];
	ex[4] = e[2] / w;
	ex[5] = e[6];
	ex[6] = e[3] / w / dt;
	ex[7] = e[7] / dt;
}

static void mode_step_matrix(struct gw_planar *p, size_t i)
{
	double ex[8];

	foh_matrix(p->om[i], p->zw2[i], p->dt, ex);
	for (int c = 0; c < 8; c++)
		p->ex[c][i] = ex[c];
}

/* Modes, their shapes and damping; the kept ones, the step they call for, and the modal
 * matrices of the meshes and the sensors. */
/* The decimation kernel: windowed sinc with its cut-off at 0.45 of the output rate. */
static void build_taps_dec(struct gw_planar *p)
{
	const int sp = p->span, d = p->decim;
	double sum = 0;

	for (int j = -sp + 1; j <= sp; j++) {
		const double x = 0.9 * j / d;
		const double s = j == 0 ? 1.0 : sin(M_PI * x) / (M_PI * x);
		const double w = blackman((double)j / sp);

		p->taps_dec[j + sp - 1] = s * w;
		sum += s * w;
	}
	for (int j = 0; j < 2 * sp; j++)
		p->taps_dec[j] /= sum;
}

static int choose_step(struct gw_planar *p, const struct gw_planar_params *pp, double rate,
		       char err[GW_ERR_MAX])
{
	const size_t n = p->n;
	double *a = malloc(2 * n * n * sizeof *a), lam[GW_PLANAR_MAX_DOF];

	if (!a)
		return -ENOMEM;
	double *v = a + n * n;

	for (size_t i = 0; i < n; i++)
		for (size_t j = 0; j < n; j++)
			a[i * n + j] = p->kmean[i * n + j] / sqrt(p->m_diag[i] * p->m_diag[j]);
	const int r = gw_jacobi_eigen(a, lam, v, n);

	if (r < 0 || !(lam[0] > 0) || !(sqrt(lam[0]) / (2 * M_PI) > 1e-3)) {
		free(a);
		snprintf(err, GW_ERR_MAX, "the planar model's stiffness matrix is singular (a body is "
			 "not held: check the bearings, supports, shaft and coupling stiffness)");
		return -EINVAL;
	}
	for (size_t i = 0; i < n; i++) {
		p->om[i] = sqrt(lam[i]);
		p->om2[i] = p->om[i] * p->om[i];
		p->zw2[i] = pp->rayleigh_alpha_per_s + pp->rayleigh_beta_s * lam[i];
		for (size_t k = 0; k < n; k++)
			p->phi[k * n + i] = v[k * n + i] / sqrt(p->m_diag[k]);
	}
	free(a);
	p->max_mode_hz = p->om[n - 1] / (2 * M_PI);
	p->nk = 1;
	for (size_t i = 0; i < n; i++)
		if (p->om[i] / (2 * M_PI) <= pp->max_kept_mode_hz)
			p->nk = i + 1;
	p->kept_mode_hz = p->om[p->nk - 1] / (2 * M_PI);
	const double dt_max = 1.0 / (pp->steps_per_mode_period * p->kept_mode_hz);
	const int ratio = (int)floor(dt_max * rate + 1e-9);

	p->rate_hz = rate;
	p->half = pp->resample_half_taps;
	if (ratio >= 1) {
		p->ratio = ratio > MAX_RATIO ? MAX_RATIO : ratio;
		p->decim = 1;
		p->span = p->half;
		p->dt = p->ratio / rate;
		build_taps(p);
	} else {
		/* an output slower than the step: integrate at a multiple of it and decimate */
		p->ratio = 1;
		p->decim = (int)ceil(1.0 / (dt_max * rate) - 1e-9);
		p->span = p->half * p->decim;
		p->dt = 1.0 / (rate * p->decim);
		if (p->span > MAX_SPAN) {
			snprintf(err, GW_ERR_MAX, "rate %g Hz too low for the planar model's %.0f Hz kept "
				 "modes (%g steps per period): at most %d steps per sample", rate,
				 p->kept_mode_hz, pp->steps_per_mode_period, MAX_SPAN / p->half);
			return -EINVAL;
		}
		build_taps_dec(p);
	}
	for (size_t i = 0; i < p->nk; i++)
		mode_step_matrix(p, i);
	const int nm = 4 * p->np;

	for (size_t i = 0; i < n; i++) {
		p->p0[i] = 0;
		for (size_t k = 0; k < n; k++)
			p->p0[i] += p->phi[k * n + i] * p->f[k];
		for (int s = 0; s < 2; s++)
			for (int j = 0; j < 2 * p->np; j++) {
				const struct vspring *me = &p->mesh[s][j];
				double b = 0;

				for (int c = 0; c < me->n; c++)
					b += me->c[c] * p->phi[(size_t)me->idx[c] * n + i];
				p->bm[i * (size_t)nm + (size_t)(s * 2 * p->np + j)] = b;
				p->bmt[s * 2 * p->np + j][i] = b;
			}
	}
	for (int k = 0; k < 3; k++)
		for (size_t i = 0; i < n; i++)
			p->ring_phi[k][i] = p->phi[dof(p, 0, B_RING, k) * n + i];
	/* the static (not kept) modes' part of the test ring mesh deflections, eta_i = p_i / w_i^2
	 * with p_i = p0_i + sum_k B_ik g_k */
	for (int j = 0; j < p->np; j++) {
		const size_t jj = (size_t)p->np + (size_t)j;

		p->c_ring[j] = 0;
		for (int k = 0; k < nm; k++)
			p->s_ring[j][k] = 0;
		for (size_t i = p->nk; i < n; i++) {
			const double bj = p->bm[i * (size_t)nm + jj] / lam[i];

			p->c_ring[j] += bj * p->p0[i];
			for (int k = 0; k < nm; k++)
				p->s_ring[j][k] += bj * p->bm[i * (size_t)nm + (size_t)k];
		}
		for (int k = 0; k < nm; k++)
			p->ring_mesh[k][3 + j] = p->s_ring[j][k];
		for (size_t i = 0; i < p->nk; i++)
			p->ring_mode[i][3 + j] = p->bm[i * (size_t)nm + jj];
		p->ring_const[3 + j] = p->c_ring[j];
	}
	for (size_t i = 0; i < p->nk; i++)
		for (int k = 0; k < 3; k++)
			p->ring_mode[i][k] = p->ring_phi[k][i];
	return 0;
}

static int build_tvms(struct gw_planar *p, const struct gw_config *cfg,
		      const struct gw_planar_opts *o, char err[GW_ERR_MAX])
{
	struct gw_config *c2 = malloc(sizeof *c2);
	int r;

	if (!c2)
		return -ENOMEM;
	/* the TVMS and the crack's potential energy at the one centre distance */
	*c2 = *cfg;
	c2->gearbox.shift_sun = p->geo.shift_sun;
	c2->gearbox.shift_planet = 0;
	c2->gearbox.shift_ring = p->geo.shift_ring;
	const struct gw_tvms_opts to = {
		.spall_severity = o->spall_severity, .crack_severity = o->crack_severity,
		.flank = o->flank == GW_FLANK_DEFAULT ? GW_FLANK_RING : o->flank,
		.size_scaling = true, .own_windows = true,
		.pitch_sp = p->geo.pitch_sp, .pitch_rp = p->geo.pitch_rp,
		.ring_phase = p->geo.ring_sun_phase, .crack_through = true,
	};

	r = gw_tvms_init_ex(&p->tvms, c2, &to, err);
	free(c2);
	if (r < 0)
		return r;
	p->k_mean[0] = gw_tvms_mean(&p->tvms, 0);
	p->k_mean[1] = gw_tvms_mean(&p->tvms, 1);
	return 0;
}

static int solve_static(const struct gw_planar *p, const double *k, const double *f, double *q)
{
	const size_t n = p->n;
	double *l = malloc(n * n * sizeof *l);
	int r;

	if (!l)
		return -ENOMEM;
	r = gw_chol_factor(k, l, n);
	if (r == 0) {
		memcpy(q, f, n * sizeof *q);
		gw_chol_solve(l, q, n);
	}
	free(l);
	return r;
}

int gw_planar_static(const struct gw_planar *p, double *q)
{
	memcpy(q, p->q_static, p->n * sizeof *q);
	return 0;
}

static void local_init(struct gw_planar *p, const struct gw_planar_params *pp)
{
	p->lm = pp->local_mass_kg;
	p->lw = 2.0 * M_PI * pp->local_hz;
	p->lex_zeta_w = pp->local_damping * p->lw;
	foh_matrix(p->lw, 2.0 * pp->local_damping * p->lw,
		   p->decim > 1 ? p->dt : 1.0 / p->rate_hz, p->lex);
}

/* The mesh excitation at stiffness k (p->k_now): the parametric term (k - k_mean) d_static of
 * every mesh moved to the load side (docs/theory.md §4: the system stays time-invariant). */
static void excitation(struct gw_planar *p, size_t modes)
{
	const size_t nm = 4 * (size_t)p->np;

	/* -(k - k_mean) d_static, as (k_mean - k) d_static: the same to the bit */
	for (size_t k = 0; k < nm; k += 2)
		st2a(p->g_now + k, (ld2a(p->k_bar + k) - ld2a(p->k_now + k)) * ld2a(p->d_bar + k));
	/* p0_i + sum_k B_ik g_k in k order, eight modes at a time, then six, or four and two (the
	 * modes rounded up to even: n is even, the rows of bmt padded) */
	const size_t m2 = (modes + 1) & ~(size_t)1;
	size_t i = 0;

	for (; i + 8 <= m2; i += 8) {
		v2df a0 = ld2a(p->p0 + i), a1 = ld2a(p->p0 + i + 2);
		v2df a2 = ld2a(p->p0 + i + 4), a3 = ld2a(p->p0 + i + 6);

		for (size_t k = 0; k < nm; k++) {
			const v2df g = { p->g_now[k], p->g_now[k] };

			a0 += ld2a(&p->bmt[k][i]) * g;
			a1 += ld2a(&p->bmt[k][i + 2]) * g;
			a2 += ld2a(&p->bmt[k][i + 4]) * g;
			a3 += ld2a(&p->bmt[k][i + 6]) * g;
		}
		st2a(p->pm + i, a0);
		st2a(p->pm + i + 2, a1);
		st2a(p->pm + i + 4, a2);
		st2a(p->pm + i + 6, a3);
	}
	if (i + 6 == m2) {
		v2df a0 = ld2a(p->p0 + i), a1 = ld2a(p->p0 + i + 2), a2 = ld2a(p->p0 + i + 4);

		for (size_t k = 0; k < nm; k++) {
			const v2df g = { p->g_now[k], p->g_now[k] };

			a0 += ld2a(&p->bmt[k][i]) * g;
			a1 += ld2a(&p->bmt[k][i + 2]) * g;
			a2 += ld2a(&p->bmt[k][i + 4]) * g;
		}
		st2a(p->pm + i, a0);
		st2a(p->pm + i + 2, a1);
		st2a(p->pm + i + 4, a2);
		return;
	}
	for (; i + 4 <= m2; i += 4) {
		v2df a0 = ld2a(p->p0 + i), a1 = ld2a(p->p0 + i + 2);

		for (size_t k = 0; k < nm; k++) {
			const v2df g = { p->g_now[k], p->g_now[k] };

			a0 += ld2a(&p->bmt[k][i]) * g;
			a1 += ld2a(&p->bmt[k][i + 2]) * g;
		}
		st2a(p->pm + i, a0);
		st2a(p->pm + i + 2, a1);
	}
	for (; i < m2; i += 2) {
		v2df a0 = ld2a(p->p0 + i);

		for (size_t k = 0; k < nm; k++) {
			const v2df g = { p->g_now[k], p->g_now[k] };

			a0 += ld2a(&p->bmt[k][i]) * g;
		}
		st2a(p->pm + i, a0);
	}
}

/* The test ring's outputs: the acceleration of its coordinates x, y, u (the kept modes') and
 * the ring mesh force of every test planet (k d linearised about the static state, as the
 * dynamics; the deflection from the kept modes and the static rest). Each sum runs in the
 * order of the modes, then the meshes, nv pairs of RING_LANES at once (a constant, so that the
 * pairs stay in registers). */
static inline __attribute__((always_inline)) void
ring_outputs_nv(const struct gw_planar *p, double *acc, double *force, const int nv)
{
	const double km = p->k_mean[1];
	const size_t nm = 4 * (size_t)p->np, nk2 = (p->nk + 1) & ~(size_t)1;
	v2df s[RING_LANES / 2];
	double out[RING_LANES] = { 0 }; /* cppcheck cannot see that nv covers every lane read */

	for (int v = 0; v < nv; v++)
		s[v] = ld2a(p->ring_const + 2 * v);
	for (size_t i = 0; i < nk2; i++) {
		const double dd = p->ddeta[i], e = p->eta[i];
		const v2df m0 = { dd, dd }, m1 = { dd, e }, m2 = { e, e };

		s[0] += ld2a(p->ring_mode[i]) * m0;
		s[1] += ld2a(p->ring_mode[i] + 2) * m1;
		for (int v = 2; v < nv; v++)
			s[v] += ld2a(p->ring_mode[i] + 2 * v) * m2;
	}
	for (size_t k = 0; k < nm; k++) {
		const v2df g = { p->g_now[k], p->g_now[k] };

		for (int v = 1; v < nv; v++)
			s[v] += ld2a(p->ring_mesh[k] + 2 * v) * g;
	}
	for (int v = 0; v < nv; v++)
		st2(out + 2 * v, s[v]);
	for (int c = 0; c < 3; c++)
		acc[c] = out[c];
	for (int j = 0; j < p->np; j++) {
		const size_t jj = (size_t)p->np + (size_t)j;

		force[j] = km * out[3 + j] + (p->k_now[jj] - km) * p->d_static[0][jj];
	}
}

static void ring_outputs(const struct gw_planar *p, double *acc, double *force)
{
	if (p->np <= 3)
		ring_outputs_nv(p, acc, force, 3);
	else
		ring_outputs_nv(p, acc, force, RING_LANES / 2);
}

/* The sensors' ring accelerations along their axes and their windowed ring mesh forces at the
 * current state. */
static void sensors_now(const struct gw_planar *p, double theta_c, double *x, double *fw)
{
	double force[GW_PLANAR_MAX_PLANETS], acc[3];

	ring_outputs(p, acc, force);
	const double ax = acc[0], ay = acc[1], au = acc[2];
	const double cc = cos(theta_c), sc = sin(theta_c);

	for (size_t k = 0; k < p->n_sensors; k++) {
		/* the sensor's angle in the carrier's frame, theta_k - theta_c */
		const double c = p->sensor_cs[k][0] * cc + p->sensor_cs[k][1] * sc;
		const double s = p->sensor_cs[k][1] * cc - p->sensor_cs[k][0] * sc;
		double f = 0;

		x[k] = p->radial ? ax * c + ay * s : -ax * s + ay * c + au * p->radius_ratio;
		/* the planet-pass window at every step: held over several steps, its jumps times
		 * the static ring force rang the housing mass at step rate / hold length +- N f_c
		 * (order 353 at -38 dB re the strongest line, 5600 steps per carrier revolution) */
		for (int j = 0; j < p->np; j++) {
			/* cos(psi_j + theta_c - theta_k) */
			const double ca = p->psi_cs[j][0] * c + p->psi_cs[j][1] * s;

			f += (1.0 + p->asym[j]) * (p->floor_w + (1.0 - p->floor_w) *
						   exp(p->kappa * (ca - 1.0))) * force[j];
		}
		fw[k] = f;
	}
}

/* The local housing mass of sensor k driven by force f over one of its steps; its
 * acceleration. */
static inline __attribute__((always_inline)) double local_step(struct gw_planar *p, size_t k,
								 double f)
{
	const double *e = p->lex, u = f / p->lm, u0 = p->lu[k];
	const double y = e[0] * p->ly[k] + e[1] * p->lv[k] + e[4] * u0 + e[6] * (u - u0);
	const double v = e[2] * p->ly[k] + e[3] * p->lv[k] + e[5] * u0 + e[7] * (u - u0);

	p->ly[k] = y;
	p->lv[k] = v;
	p->lu[k] = u;
	p->la[k] = u - 2.0 * (p->lex_zeta_w) * v - p->lw * p->lw * y;
	return p->la[k];
}

static void push_hist(struct gw_planar *p, const double *x, const double *fw)
{
	const int len = 2 * p->span;

	for (size_t k = 0; k < p->n_sensors; k++) {
		p->hist[k][p->hpos][0] = p->hist[k][p->hpos + len][0] = x[k];
		p->hist[k][p->hpos][1] = p->hist[k][p->hpos + len][1] = fw[k];
	}
	p->hpos = (p->hpos + 1) % len;
}

/* Static equilibrium at mean stiffness (the mesh deflections the excitation scales), then at
 * the t = 0 stiffness: the start, with no start-up transient. */
static int build_initial(struct gw_planar *p, char err[GW_ERR_MAX])
{
	double x[GW_MAX_SENSORS], fw[GW_MAX_SENSORS];

	if (solve_static(p, p->kmean, p->f, p->q_static) < 0) {
		snprintf(err, GW_ERR_MAX, "the planar model's stiffness is singular");
		return -EDOM;
	}
	for (int s = 0; s < 2; s++)
		for (int j = 0; j < 2 * p->np; j++) {
			p->d_static[s][j] = vdot(&p->mesh[s][j], p->q_static);
			p->d_bar[s * 2 * p->np + j] = p->d_static[s][j];
			p->k_bar[s * 2 * p->np + j] = p->k_mean[j >= p->np];
		}
	stiffness_at(p, 0.0, 0.0, p->k_now);
	excitation(p, p->n);
	for (size_t i = 0; i < p->nk; i++) {
		p->eta[i] = p->pm[i] / (p->om[i] * p->om[i]);
		p->deta[i] = p->ddeta[i] = 0;
	}
	p->crev_half = carrier_revs(p, 0.5 * p->dt);
	sensors_now(p, 0.0, x, fw);
	/* history before t = 0: the rig at rest in equilibrium, the housing deflected statically */
	for (size_t k = 0; k < p->n_sensors; k++) {
		p->lu[k] = fw[k] / p->lm;
		p->ly[k] = p->lu[k] / (p->lw * p->lw);
		p->lv[k] = p->la[k] = 0;
	}
	for (int i = 0; i < 2 * p->span; i++)
		push_hist(p, x, fw);
	(void)err;
	return 0;
}

int gw_planar_new(const struct gw_config *cfg, const struct gw_planar_params *pp,
		  const struct gw_planar_opts *o, struct gw_planar **out, char err[GW_ERR_MAX])
{
	const struct gw_gearbox *g = &cfg->gearbox;
	struct gw_planar *p;
	struct gw_kinematics kin;
	int r;

	*out = NULL;
	if (g->n_planets > GW_PLANAR_MAX_PLANETS) {
		snprintf(err, GW_ERR_MAX, "%.300s: the planar model takes at most %d planets", cfg->path,
			 GW_PLANAR_MAX_PLANETS);
		return -EINVAL;
	}
	if (cfg->n_sensors > GW_MAX_SENSORS)
		return -EINVAL;
	p = calloc(1, sizeof *p);
	if (!p)
		return -ENOMEM;
	p->np = g->n_planets;
	p->npb = 3u * (3u + (size_t)p->np);
	p->n = 2 * p->npb;
	const size_t n = p->n;

	p->kc = calloc(n * n, sizeof(double));
	p->kmean = calloc(n * n, sizeof(double));
	p->phi = calloc(n * n, sizeof(double));
	p->bm = calloc(n * 4 * (size_t)p->np, sizeof(double));
	if (!p->kc || !p->kmean || !p->phi || !p->bm) {
		snprintf(err, GW_ERR_MAX, "out of memory");
		r = -ENOMEM;
		goto fail;
	}
	if ((r = gw_planar_geometry(g, pp->centre_distance_mm, &p->geo, err)) < 0 ||
	    (r = build_tvms(p, cfg, o, err)) < 0)
		goto fail;
	if (!isfinite(o->load_nm) || fabs(o->load_nm) > 1e6) {
		snprintf(err, GW_ERR_MAX, "load %g N m is out of range [-1e6, 1e6]", o->load_nm);
		r = -EINVAL;
		goto fail;
	}
	names_and_masses(p, cfg, pp);
	springs(p, cfg, pp);
	p->f[dof(p, 0, B_RING, 2)] += o->load_nm / p->geo.rb_r;
	memcpy(p->kmean, p->kc, n * n * sizeof(double));
	for (int s = 0; s < 2; s++)
		for (int j = 0; j < 2 * p->np; j++)
			add_vspring(p->kmean, n, &p->mesh[s][j], p->k_mean[j >= p->np]);
	if ((r = choose_step(p, pp, o->rate_hz, err)) < 0 ||
	    (r = gw_kin_compute(g, 1.0, &kin)) < 0)
		goto fail;
	p->carrier_per_input = kin.carrier_hz;
	p->zr = g->zr;
	p->profile = o->profile;
	p->stage_phase = pp->stage_phase_cycles;
	p->ramp = pp->mesh_ramp_cycles;
	p->win_sun = pwin_make(0.0, p->tvms.eps_sp - 1.0, p->ramp, 1.0);
	p->win_ring = pwin_make(0.0, p->tvms.eps_rp - 1.0, p->ramp, 1.0);
	p->win_crack = pwin_make(0.0, p->tvms.eps_sp, p->ramp, p->tvms.zs);
	p->win_spall_sun = pwin_make(p->tvms.spall_start, p->tvms.spall_end, p->ramp, p->tvms.zp);
	p->win_spall_ring = pwin_make(p->tvms.ring_spall_start, p->tvms.ring_spall_end, p->ramp,
				      p->tvms.zp);
	p->n_sensors = cfg->n_sensors;
	for (size_t k = 0; k < cfg->n_sensors; k++) {
		p->sensor_angle[k] = cfg->sensor[k].angle_deg * M_PI / 180.0;
		p->sensor_cs[k][0] = cos(p->sensor_angle[k]);
		p->sensor_cs[k][1] = sin(p->sensor_angle[k]);
	}
	p->radius_ratio = pp->sensor_radius_mm * 1e-3 / p->geo.rb_r;
	p->radial = pp->sensor_axis_radial;
	p->kappa = pp->window_kappa;
	p->floor_w = pp->window_floor;
	for (int j = 0; j < p->np; j++) {
		p->psi_cs[j][0] = cos(2.0 * M_PI * j / p->np);
		p->psi_cs[j][1] = sin(2.0 * M_PI * j / p->np);
	}
	memcpy(p->asym, pp->path_asymmetry, sizeof p->asym);
	local_init(p, pp);
	if ((r = build_initial(p, err)) < 0)
		goto fail;
	*out = p;
	return 0;
fail:
	if (!err[0])
		snprintf(err, GW_ERR_MAX, "cannot build the planar model: %s", strerror(-r));
	gw_planar_free(p);
	return r;
}

void gw_planar_free(struct gw_planar *p)
{
	if (!p)
		return;
	free(p->kc);
	free(p->kmean);
	free(p->phi);
	free(p->bm);
	free(p);
}

static int one_step(struct gw_planar *p)
{
	const double t = (double)(p->step + 1) * p->dt;
	/* the step's stiffness: the mean over [t - dt / 2, t + dt / 2) */
	const double c0 = p->crev_half, c1 = carrier_revs(p, t + 0.5 * p->dt);
	const double crev = 0.5 * (c0 + c1);
	const size_t nk2 = (p->nk + 1) & ~(size_t)1;
	double pold[GW_PLANAR_MAX_DOF] VA;

	p->crev_half = c1;
	memcpy(pold, p->pm, nk2 * sizeof *pold);
	stiffness_at(p, p->zr * c0, p->zr * (c1 - c0), p->k_now);
	excitation(p, nk2);
	/* two modes at a time (a padding mode has ex = 0 and no share in any output) */
	for (size_t i = 0; i < nk2; i += 2) {
		const v2df z0 = ld2a(p->eta + i), z1 = ld2a(p->deta + i), pm = ld2a(p->pm + i);
		const v2df u0 = ld2a(pold + i), du = pm - u0;
		const v2df eta = ld2a(p->ex[0] + i) * z0 + ld2a(p->ex[1] + i) * z1 +
				 ld2a(p->ex[4] + i) * u0 + ld2a(p->ex[6] + i) * du;
		const v2df deta = ld2a(p->ex[2] + i) * z0 + ld2a(p->ex[3] + i) * z1 +
				  ld2a(p->ex[5] + i) * u0 + ld2a(p->ex[7] + i) * du;

		st2a(p->eta + i, eta);
		st2a(p->deta + i, deta);
		st2a(p->ddeta + i, pm - ld2a(p->zw2 + i) * deta - ld2a(p->om2 + i) * eta);
	}
	p->step++;
	const double theta_c = 2.0 * M_PI * crev;
	double x[GW_MAX_SENSORS], fw[GW_MAX_SENSORS];

	sensors_now(p, theta_c, x, fw);
	for (size_t k = 0; k < p->n_sensors; k++) {
		if (!isfinite(x[k]) || !isfinite(fw[k]))
			return -ERANGE;
		if (p->decim > 1)
			x[k] += local_step(p, k, fw[k]);
	}
	push_hist(p, x, fw);
	return 0;
}

int gw_planar_run(struct gw_planar *p, double *accel, size_t frames)
{
	const int h = p->half, sp = p->span, len = 2 * sp, rn = p->ratio, d = p->decim;

	for (size_t f = 0; f < frames; f++, p->frame++) {
		/* frame / rn and frame % rn, counted rather than divided (a 64-bit division takes
		 * tens of cycles, per sample) */
		const uint64_t base = d > 1 ? p->frame * (uint64_t)d : p->frame_base;
		const int r = p->frame_phase;

		if (++p->frame_phase == rn) {
			p->frame_phase = 0;
			p->frame_base++;
		}

		/* x[base + span] is needed: steps done so far give x[0 .. step] */
		while (p->step < base + (uint64_t)sp) {
			const int e = one_step(p);

			if (e < 0)
				return e;
		}
		/* the loop stops at step == base + span: the history, oldest first from hpos, is
		 * x[base - span + 1 .. base + span] */
		const int start = p->hpos;

		for (size_t k = 0; k < p->n_sensors; k++) {
			const double(*x)[2] = &p->hist[k][start];
			double y = 0, force = 0;

			if (d > 1) {
				/* the local oscillator ran at the step: decimate the sum */
				for (int j = 0; j < len; j++)
					y += p->taps_dec[j] * x[j][0];
				accel[f * p->n_sensors + k] = y;
				continue;
			}
			if (rn == 1) {
				y = x[h - 1][0];
				force = x[h - 1][1];
			} else {
				const v2df *w = p->taps2[r];
				v2df yf = { 0, 0 };

				/* len = 2 span is even */
				int j = 0;

				for (; j + 4 <= len; j += 4) {
					yf += w[j] * ld2a(x[j]);
					yf += w[j + 1] * ld2a(x[j + 1]);
					yf += w[j + 2] * ld2a(x[j + 2]);
					yf += w[j + 3] * ld2a(x[j + 3]);
				}
				if (j < len) {
					yf += w[j] * ld2a(x[j]);
					yf += w[j + 1] * ld2a(x[j + 1]);
				}
				y = yf[0];
				force = yf[1];
			}
			accel[f * p->n_sensors + k] = y + local_step(p, k, force);
		}
	}
	return 0;
}

size_t gw_planar_dof(const struct gw_planar *p)
{
	return p->n;
}

size_t gw_planar_sensors(const struct gw_planar *p)
{
	return p->n_sensors;
}

const char *gw_planar_dof_name(const struct gw_planar *p, size_t i)
{
	return i < p->n ? p->names[i] : "?";
}

double gw_planar_step_s(const struct gw_planar *p)
{
	return p->dt;
}

int gw_planar_ratio(const struct gw_planar *p)
{
	return p->ratio;
}

double gw_planar_max_mode_hz(const struct gw_planar *p)
{
	return p->max_mode_hz;
}

double gw_planar_kept_mode_hz(const struct gw_planar *p)
{
	return p->kept_mode_hz;
}

size_t gw_planar_factorisations(const struct gw_planar *p)
{
	(void)p;
	return 1; /* time-invariant: one effective matrix */
}

const struct gw_planar_geometry *gw_planar_geom(const struct gw_planar *p)
{
	return &p->geo;
}

const struct gw_tvms *gw_planar_tvms(const struct gw_planar *p)
{
	return &p->tvms;
}

void gw_planar_tvms_at(const struct gw_planar *p, double t_s, double *k)
{
	stiffness_at(p, p->zr * gw_profile_revs(p->profile, t_s, NULL) * p->carrier_per_input, 0.0, k);
}

/* Modal forces of every mode at the last step's excitation (the static modes' included). */
static void all_modal_forces(const struct gw_planar *p, double *pf)
{
	const size_t nm = 4 * (size_t)p->np;

	for (size_t i = 0; i < p->n; i++) {
		pf[i] = p->p0[i];
		for (size_t k = 0; k < nm; k++)
			pf[i] += p->bm[i * nm + k] * p->g_now[k];
	}
}

void gw_planar_state(const struct gw_planar *p, double *q, double *v, double *a)
{
	const size_t n = p->n;
	double pf[GW_PLANAR_MAX_DOF];

	all_modal_forces(p, pf);
	for (size_t k = 0; k < n; k++) {
		double qk = 0, vk = 0, ak = 0;

		for (size_t i = 0; i < n; i++) {
			const double ph = p->phi[k * n + i];

			if (i < p->nk) {
				qk += ph * p->eta[i];
				vk += ph * p->deta[i];
				ak += ph * p->ddeta[i];
			} else {
				qk += ph * pf[i] / (p->om[i] * p->om[i]);
			}
		}
		if (q)
			q[k] = qk;
		if (v)
			v[k] = vk;
		if (a)
			a[k] = ak;
	}
}

int gw_planar_set_state(struct gw_planar *p, const double *q, const double *v)
{
	const size_t n = p->n;

	for (size_t i = 0; i < p->nk; i++) {
		double e = 0, de = 0;

		for (size_t k = 0; k < n; k++) {
			e += p->phi[k * n + i] * p->m_diag[k] * q[k];
			de += p->phi[k * n + i] * p->m_diag[k] * v[k];
		}
		p->eta[i] = e;
		p->deta[i] = de;
		p->ddeta[i] = p->pm[i] - p->zw2[i] * de - p->om[i] * p->om[i] * e;
	}
	return 0;
}

double gw_planar_energy(const struct gw_planar *p)
{
	double pf[GW_PLANAR_MAX_DOF], e = 0;

	all_modal_forces(p, pf);
	for (size_t i = 0; i < p->n; i++) {
		const double w2 = p->om[i] * p->om[i];

		if (i < p->nk)
			e += 0.5 * p->deta[i] * p->deta[i] + 0.5 * w2 * p->eta[i] * p->eta[i] -
			     pf[i] * p->eta[i];
		else
			e -= 0.5 * pf[i] * pf[i] / w2;
	}
	return e;
}

void gw_planar_mesh_deflections(const struct gw_planar *p, const double *q, int stage,
				double *d_sun, double *d_ring)
{
	for (int j = 0; j < p->np; j++) {
		d_sun[j] = vdot(&p->mesh[stage][j], q);
		d_ring[j] = vdot(&p->mesh[stage][p->np + j], q);
	}
}
