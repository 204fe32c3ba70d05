#include "tvms.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>

static double involute(double a)
{
	return tan(a) - a;
}

/* Half the tooth's angular thickness on the base circle (external gear, profile shift x). */
static double half_base_angle(int z, double alpha0, double x)
{
	return M_PI / (2.0 * z) + involute(alpha0) + 2.0 * x * tan(alpha0) / z;
}

struct tooth {
	double rb_m, alpha2, width_m, e_pa, g_pa;
	bool cracked;
	/* the crack tip's distance from the centreline, on the cracked side (< 0: past it; only
	 * with through = true, else held at 0) */
	double hq_m;
};

/* Bending + shear + axial compliance (m/N) of one tooth loaded at roll angle t (Tian 2004):
 * the section at involute parameter a runs from a = alpha2 (root, on the base circle) to
 * a = -alpha1 (the load), alpha1 = t - alpha2 the load's angle to the section. */
static double tooth_compliance(const struct tooth *th, double t)
{
	const double rb = th->rb_m, a2 = th->alpha2, a1 = t - a2;
	const double ca1 = cos(a1), sa1 = sin(a1);
	const double d = rb * (cos(a1) + (a1 + a2) * sin(a1) - cos(a2));
	const double h1 = rb * ((a1 + a2) * cos(a1) - sin(a1));
	const int n = 400; /* Simpson intervals: converged to < 1e-6 for these shapes */
	double sum = 0.0;

	if (!(a2 + a1 > 0))
		return 0.0;
	for (int i = 0; i <= n; i++) {
		const double a = -a1 + (a2 + a1) * i / n;
		const double x = rb * (cos(a) + (a - a2) * sin(a) - cos(a2));
		const double h = rb * (sin(a) + (a2 - a) * cos(a));
		const double dxda = rb * (a2 - a) * cos(a);
		const double thick = th->cracked ? h + fmin(h, th->hq_m) : 2.0 * h;

		if (!(thick > 0))
			return INFINITY; /* the section is cut through: the tooth carries nothing */
		const double area = th->width_m * thick;
		const double inertia = th->width_m * thick * thick * thick / 12.0;
		const double m = ca1 * (d - x) - sa1 * h1;
		const double f = (m * m / (th->e_pa * inertia) + 1.2 * ca1 * ca1 / (th->g_pa * area) +
				  sa1 * sa1 / (th->e_pa * area)) * dxda;
		const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);

		sum += w * f;
	}
	return sum * (a2 + a1) / n / 3.0;
}

/* Mean pair stiffness over the sun tooth's contact, and the mean loss 1 - k_cracked/k. through:
 * a crack past the centreline keeps going along its straight path (the ligament shrinks until the
 * tip reaches the opposite flank at the root, loss 1); else it is held at the centreline (the
 * torsional model's crack, kept as it was). */
static void pe_pair(const struct gw_config *cfg, double depth_mm, bool through, double *k_mean,
		    double *loss)
{
	const struct gw_gearbox *g = &cfg->gearbox;
	const struct gw_model_cfg *mc = &cfg->model;
	struct gw_contact c;
	const double alpha0 = g->pressure_angle_deg * M_PI / 180.0, m = g->module_mm * 1e-3;
	const double e = mc->young_modulus_pa, nu = mc->poisson_ratio;

	*k_mean = 0;
	*loss = 0;
	if (gw_kin_contact_ratios(g, &c) < 0)
		return;
	struct tooth sun = {
		.rb_m = m * g->zs / 2.0 * cos(alpha0),
		.alpha2 = half_base_angle(g->zs, alpha0, g->shift_sun),
		.width_m = g->face_width_mm * 1e-3, .e_pa = e, .g_pa = e / (2.0 * (1.0 + nu)),
		.cracked = false, .hq_m = 0,
	};
	struct tooth planet = sun;

	planet.rb_m = m * g->zp / 2.0 * cos(alpha0);
	planet.alpha2 = half_base_angle(g->zp, alpha0, g->shift_planet);
	struct tooth cracked = sun;
	const double nu_rad = cfg->model.crack_angle_deg * M_PI / 180.0;
	const double h_root = sun.rb_m * sin(sun.alpha2);

	cracked.cracked = true;
	cracked.hq_m = h_root - depth_mm * 1e-3 * sin(nu_rad);
	if (!through)
		cracked.hq_m = fmax(0.0, cracked.hq_m);

	const double ra_s = m * (g->zs / 2.0 + g->addendum_coeff + g->shift_sun);
	const double t_tip = tan(acos(sun.rb_m / ra_s));
	const double t_start = t_tip - c.sun_planet * 2.0 * M_PI / g->zs;
	const double a_op = c.op_angle_sp_deg * M_PI / 180.0, centre = c.centre_sp_mm * 1e-3;
	const double loa = centre * sin(a_op); /* between the base-circle tangency points */
	const double hertz = 4.0 * (1.0 - nu * nu) / (M_PI * e * sun.width_m);
	const int n = 64;
	double ksum = 0, lsum = 0;

	for (int i = 0; i < n; i++) {
		const double ts = t_start + (t_tip - t_start) * (i + 0.5) / n;
		const double tp = (loa - sun.rb_m * ts) / planet.rb_m;
		const double base = hertz + tooth_compliance(&planet, tp);
		const double k_h = 1.0 / (base + tooth_compliance(&sun, ts));
		const double k_c = 1.0 / (base + tooth_compliance(depth_mm > 0 ? &cracked : &sun, ts));

		ksum += depth_mm > 0 ? k_c : k_h;
		lsum += 1.0 - k_c / k_h;
	}
	*k_mean = ksum / n;
	*loss = lsum / n;
}

double gw_tvms_pe_pair_stiffness(const struct gw_config *cfg, double depth_mm)
{
	double k, loss;

	pe_pair(cfg, depth_mm, false, &k, &loss);
	return k;
}

double gw_tvms_crack_through_mm(const struct gw_config *cfg)
{
	const struct gw_gearbox *g = &cfg->gearbox;
	const double alpha0 = g->pressure_angle_deg * M_PI / 180.0;
	const double rb = g->module_mm * g->zs / 2.0 * cos(alpha0);
	const double h_root = rb * sin(half_base_angle(g->zs, alpha0, g->shift_sun));

	return 2.0 * h_root / sin(cfg->model.crack_angle_deg * M_PI / 180.0);
}

double gw_tvms_crack_loss(const struct gw_config *cfg, double depth_mm, bool through)
{
	double k, loss;

	pe_pair(cfg, depth_mm, through, &k, &loss);
	return loss;
}

/* Roll length on the planet's involute covered by a profile arc of width_m centred on the
 * pitch point: the arc length from the base circle is rb phi^2 / 2 at roll angle phi. */
static double spall_roll_m(double rb, double alpha0, double width_m)
{
	const double phi0 = tan(alpha0), s0 = rb * phi0 * phi0 / 2.0;
	const double s_lo = fmax(0.0, s0 - width_m / 2.0), s_hi = s0 + width_m / 2.0;

	return rb * (sqrt(2.0 * s_hi / rb) - sqrt(2.0 * s_lo / rb));
}

int gw_tvms_init(struct gw_tvms *t, const struct gw_config *cfg, double spall_severity,
		 double crack_severity, char err[GW_ERR_MAX])
{
	const struct gw_tvms_opts o = { .spall_severity = spall_severity,
					.crack_severity = crack_severity, .flank = GW_FLANK_BOTH };

	return gw_tvms_init_ex(t, cfg, &o, err);
}

int gw_tvms_init_ex(struct gw_tvms *t, const struct gw_config *cfg, const struct gw_tvms_opts *o,
		    char err[GW_ERR_MAX])
{
	const struct gw_gearbox *g = &cfg->gearbox;
	const struct gw_model_cfg *mc = &cfg->model;
	const double spall_severity = o->spall_severity, crack_severity = o->crack_severity;
	struct gw_contact c;

	if (!(spall_severity >= 0) || !(crack_severity >= 0) || spall_severity > 100 ||
	    crack_severity > 100) {
		snprintf(err, GW_ERR_MAX, "severities must be in [0, 100]");
		return -EINVAL;
	}
	if (gw_kin_contact_ratios(g, &c) < 0 || c.sun_planet >= 2.0 || c.ring_planet >= 2.0) {
		snprintf(err, GW_ERR_MAX, "%.300s: [gearbox]: the square-wave TVMS needs contact ratios "
			 "in [1, 2)", cfg->path);
		return -EINVAL;
	}
	*t = (struct gw_tvms){
		.n_planets = g->n_planets, .zs = g->zs, .zp = g->zp, .zr = g->zr,
		.eps_sp = c.sun_planet, .eps_rp = c.ring_planet,
		.k_sp_min = mc->k_sp_min_n_per_m, .k_sp_max = mc->k_sp_max_n_per_m,
		.k_rp_min = mc->k_rp_min_n_per_m, .k_rp_max = mc->k_rp_max_n_per_m,
		.ring_phase = o->ring_phase,
	};
	if (g->n_planets > GW_TVMS_MAX_PLANETS) {
		snprintf(err, GW_ERR_MAX, "at most %d planets", GW_TVMS_MAX_PLANETS);
		return -EINVAL;
	}
	for (int p = 0; p < g->n_planets; p++) {
		t->sun_offset[p] = (double)g->zs * p / g->n_planets;
		t->ring_offset[p] = (double)g->zr * p / g->n_planets;
	}
	const double alpha0 = g->pressure_angle_deg * M_PI / 180.0;
	const double rb_p = g->module_mm * 1e-3 * g->zp / 2.0 * cos(alpha0);
	const double pitch_base = M_PI * g->module_mm * 1e-3 * cos(alpha0);
	const double size = o->size_scaling ? spall_severity : 1.0;
	const double span = spall_roll_m(rb_p, alpha0, size * mc->spall_width_mm * 1e-3) / pitch_base;

	if (o->own_windows) {
		t->spall_start = fmax(0.0, o->pitch_sp - span / 2.0);
		t->spall_end = fmin(c.sun_planet, o->pitch_sp + span / 2.0);
		t->ring_spall_start = fmax(0.0, o->pitch_rp - span / 2.0);
		t->ring_spall_end = fmin(c.ring_planet, o->pitch_rp + span / 2.0);
	} else {
		const double mid = c.sun_planet / 2.0;

		t->spall_start = fmax(0.0, mid - span / 2.0);
		t->spall_end = fmin(fmin(c.sun_planet, c.ring_planet), mid + span / 2.0);
		t->ring_spall_start = t->spall_start;
		t->ring_spall_end = t->spall_end;
	}
	t->spall_meshes = o->flank == GW_FLANK_SUN ? 1u : o->flank == GW_FLANK_RING ? 2u : 3u;
	t->spall_loss = o->size_scaling
		? fmin(1.0, spall_severity * mc->spall_length_mm / g->face_width_mm)
		: fmin(1.0, spall_severity * fmin(1.0, mc->spall_length_mm / g->face_width_mm));
	if (mc->spall_length_mm <= 0 || mc->spall_width_mm <= 0 || mc->spall_depth_mm <= 0 ||
	    !(span > 0))
		t->spall_loss = 0;
	double loss;

	pe_pair(cfg, 0, false, &t->crack_pair_n_per_m, &loss);
	pe_pair(cfg, crack_severity * mc->crack_depth_mm, o->crack_through, &(double){ 0 }, &loss);
	t->crack_loss = crack_severity > 0 ? fmin(1.0, fmax(0.0, loss)) : 0.0;
	return 0;
}

/* floor() is a libm call without SSE4.1; this is exact for |x| < 2^63 (mesh-cycle counts
 * reach 1e10 only after years of simulated running) and several times faster. */
static inline double fast_floor(double x)
{
	const double t = (double)(int64_t)x;

	return t > x ? t - 1.0 : t;
}

static double frac(double x)
{
	return x - fast_floor(x);
}

static double cycles_since(double c, double period, double inv_period)
{
	return c - period * fast_floor(c * inv_period);
}

uint64_t gw_tvms_codes(const struct gw_tvms *t, double phi, uint8_t *code)
{
	const int n = t->n_planets;
	const double inv_zs = 1.0 / t->zs, inv_zp = 1.0 / t->zp;
	uint64_t key = 0;

	for (int p = 0; p < n; p++) {
		const double cs = phi - t->sun_offset[p];
		const double cr = phi + t->ring_offset[p] + t->ring_phase;
		unsigned s = frac(cs) < t->eps_sp - 1.0 ? GW_TVMS_DOUBLE : 0;
		unsigned r = frac(cr) < t->eps_rp - 1.0 ? GW_TVMS_DOUBLE : 0;

		if (t->crack_loss > 0 && cycles_since(cs, t->zs, inv_zs) < t->eps_sp)
			s |= GW_TVMS_CRACK;
		if (p == 0 && t->spall_loss > 0) {
			const double ds = cycles_since(cs, t->zp, inv_zp);
			const double dr = cycles_since(cr - 0.5 * t->zp, t->zp, inv_zp);

			if ((t->spall_meshes & 1u) && ds >= t->spall_start && ds < t->spall_end)
				s |= GW_TVMS_SPALL;
			if ((t->spall_meshes & 2u) && dr >= t->ring_spall_start && dr < t->ring_spall_end)
				r |= GW_TVMS_SPALL;
		}
		code[p] = (uint8_t)s;
		code[n + p] = (uint8_t)r;
		/* exact up to 10 planets; beyond, a fold (callers compare the codes themselves) */
		key ^= (uint64_t)s << ((3 * p) % 62);
		key ^= (uint64_t)r << ((3 * (n + p)) % 62);
	}
	return key;
}

double gw_tvms_stiffness(const struct gw_tvms *t, int ring, unsigned code)
{
	const double kmin = ring ? t->k_rp_min : t->k_sp_min, kmax = ring ? t->k_rp_max : t->k_sp_max;
	const bool dbl = code & GW_TVMS_DOUBLE;
	const double k = dbl ? kmax : kmin, pair = dbl ? kmax / 2.0 : kmin;
	double loss = 0;

	if (code & GW_TVMS_SPALL)
		loss += t->spall_loss;
	if (code & GW_TVMS_CRACK)
		loss += t->crack_loss;
	return k - pair * fmin(1.0, loss);
}

double gw_tvms_mean(const struct gw_tvms *t, int ring)
{
	const double eps = ring ? t->eps_rp : t->eps_sp;
	const double kmin = ring ? t->k_rp_min : t->k_sp_min, kmax = ring ? t->k_rp_max : t->k_sp_max;

	return kmin + (eps - 1.0) * (kmax - kmin);
}
