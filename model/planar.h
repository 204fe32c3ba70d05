/* The planar lumped-mass model of the two-stage back-to-back rig (Lin & Parker 1999), selected
 * by gw_sim_opts.model = GW_MODEL_PLANAR (docs/theory.md §4, §4b; seed Eq. 1-9).
 *
 * Coordinates, per stage (0 test, 1 reaction), in the frame turning with the nominal carrier:
 * carrier, ring, sun (x, y, u = r theta; r = centre distance a for the carrier, base radius for
 * the gears), then each planet n at psi_n = 2 pi n / N (zeta radial, eta tangential, u); 3 (3 + N)
 * per stage, 36 for the rig. Gyroscopic and centripetal terms are left out (the carrier turns at
 * 3 Hz against modes of 100 Hz and more). Deflections, alpha_s, alpha_r the operating pressure
 * angles at the one centre distance a:
 *   sun-planet n   -x_s sin(psi_n - alpha_s) + y_s cos(psi_n - alpha_s) + u_s
 *                  - zeta_n sin alpha_s - eta_n cos alpha_s + u_n
 *   ring-planet n  -x_r sin(psi_n + alpha_r) + y_r cos(psi_n + alpha_r) + u_r
 *                  + zeta_n sin alpha_r - eta_n cos alpha_r - u_n
 *   planet bearing x_c cos psi_n + y_c sin psi_n - zeta_n (radial),
 *                  -x_c sin psi_n + y_c cos psi_n + u_c - eta_n (tangential)
 * A rigid rotation or translation of a stage strains none of them (test_model_planar.c). Supports:
 * each central member on isotropic radial springs to ground (isotropic: an anisotropic support
 * would make K depend on the carrier angle in this frame), the reaction ring's torsional support, the sun shaft (torsion) and the carrier
 * hub (torsion and translation) between the stages, the motor coupling on the reaction sun.
 * Mesh stiffness: model/tvms.h at the one centre distance (struct gw_planar_geometry), each mesh
 * its own spall window, the sun-ring phase of a planet from its tooth geometry, the reaction
 * stage shifted by stage_phase_cycles.
 *
 * Mesh excitation: K(t) = K_mean + sum_j (k_j(t) - k_mean) v_j v_j', and the time-varying part
 * acts on the static deflection: M q'' + C q' + K_mean q = f - sum_j (k_j(t) - k_mean) d_j v_j,
 * d_j = v_j' q_static (the first-order parametric term: the dynamic deflections are microns
 * against tens of microns of static deflection). The system is then time-invariant.
 * Integration, in the modes of (M, K_mean) with Rayleigh damping C = alpha M + beta K_mean
 * (diagonal in them): modes up to max_kept_mode_hz exactly for a force linear over the step
 * (first-order hold, Van Loan's exponential: no period error at any step), the others
 * quasi-statically (eta = p / w^2: their deflection kept, their acceleration left out).
 * dt = R / rate, R the largest integer with dt <= 1 / (steps_per_mode_period * f_kept), f_kept
 * the highest kept mode; each step's stiffness is its mean over the step (a box filter before
 * the sampling); then windowed-sinc interpolation by R to the output rate. An output slower than
 * the step is integrated at D times its rate and decimated (windowed sinc, cut at 0.45 rate).
 * Sensor k at ring angle theta_k reads, in m/s^2,
 *   a_k = acceleration of the test ring at theta_k along sensor_axis (tangential or radial,
 *         at sensor_radius_mm) + acceleration of a local housing mass m_h on k_h (local_hz):
 *   m_h y'' + c_h y' + k_h y = sum_n w_n F_rn,  w_n = (1 + asym_n) (floor + (1 - floor)
 *         exp(kappa (cos(psi_n + theta_c - theta_k) - 1)))
 * F_rn the ring mesh force of planet n (static part included: it moves y, not y''), the
 * oscillator integrated exactly for a force linear over the output period (the step when
 * decimating).
 * Both terms are accelerations of model coordinates: zero at DC, no hand-set resonances. */
#ifndef GW_PLANAR_H
#define GW_PLANAR_H

#include <stddef.h>

#include "conf/config.h"
#include "profile.h"
#include "tvms.h"

#define GW_PLANAR_MAX_PLANETS 6
#define GW_PLANAR_MAX_DOF (2 * 3 * (3 + GW_PLANAR_MAX_PLANETS))



/* The planar model's own parameters (etc/model-planar.conf), beside the [model] inertias,
 * mesh and shaft stiffnesses it shares with the torsional model. */
struct gw_planar_params {
	char path[4096];                 /* where they were read, "" = defaults */
	double sun_mass_kg, ring_mass_kg, carrier_mass_kg, arm_mass_kg;
	double k_sun_bearing, k_carrier_bearing, k_planet_bearing;   /* N/m */
	double k_ring_test, k_ring_reaction;                         /* N/m */
	double k_hub_radial;             /* between the carriers, N/m */
	double rayleigh_alpha_per_s, rayleigh_beta_s;
	double centre_distance_mm;       /* operating, both meshes */
	double stage_phase_cycles;       /* reaction stage mesh phase after the test stage's */
	double mesh_ramp_cycles;         /* each stiffness edge a smooth step this long */
	double steps_per_mode_period, max_kept_mode_hz;
	int resample_half_taps;          /* interpolation kernel half length, integration steps */
	int sensor_axis_radial;          /* 0 tangential, 1 radial */
	double sensor_radius_mm;
	double window_kappa, window_floor;
	double path_asymmetry[GW_PLANAR_MAX_PLANETS];
	double local_mass_kg, local_hz, local_damping;
	double planet1_pin_error_um;     /* test stage, tangential */
	double pin_error_um[GW_PLANAR_MAX_PLANETS]; /* test stage, tangential, each planet (planet 1:
						     * added to planet1_pin_error_um) */
};

/* The built-in defaults (the fitted values of etc/model-planar.conf). */
void gw_planar_params_default(struct gw_planar_params *p);

/* Read key = value lines of a [planar] section over the defaults. 0, or -errno with err set to
 * "FILE:LINE: what was expected". */
int gw_planar_params_load(const char *path, struct gw_planar_params *p, char err[GW_ERR_MAX]);

/* The parameters for the configuration at config_path: `explicit` when given, else
 * model-planar.conf in the configuration's folder when there is one, else the built-in
 * defaults (equal to the shipped file: test_model_planar.c checks it). 0 or -errno, err set. */
int gw_planar_params_for(const char *config_path, const char *explicit_path,
			 struct gw_planar_params *p, char err[GW_ERR_MAX]);

/* The one-centre-distance geometry: the profile shifts that put both meshes at a (planet
 * unshifted), the operating pressure angles, contact ratios, and where each mesh's pair
 * crosses its pitch point (mesh cycles after engagement). */
struct gw_planar_geometry {
	double a_m, rb_s, rb_p, rb_r;
	double alpha_s, alpha_r;         /* operating pressure angles, rad */
	double shift_sun, shift_ring;
	double eps_sp, eps_rp;
	double pitch_sp, pitch_rp;       /* cycles from engagement to the pitch point */
	double ring_sun_phase;           /* ring mesh cycles ahead of the sun mesh, one planet */
};

int gw_planar_geometry(const struct gw_gearbox *g, double centre_mm,
		       struct gw_planar_geometry *out, char err[GW_ERR_MAX]);

/* A built model (model.c wraps it as struct gw_model). */
struct gw_planar;

struct gw_planar_opts {
	double spall_severity, crack_severity; /* 0 = healthy */
	enum gw_spall_flank flank;
	double load_nm;
	double rate_hz;
	const struct gw_profile *profile;
};

int gw_planar_new(const struct gw_config *cfg, const struct gw_planar_params *pp,
		  const struct gw_planar_opts *o, struct gw_planar **out, char err[GW_ERR_MAX]);
void gw_planar_free(struct gw_planar *p);

/* The next `frames` output samples of every sensor (frame-major, n_sensors each, m/s^2).
 * 0, or -ERANGE when the response is not finite. No allocation. */
int gw_planar_run(struct gw_planar *p, double *accel, size_t frames);

size_t gw_planar_dof(const struct gw_planar *p);
size_t gw_planar_sensors(const struct gw_planar *p);
/* "test.ring.x", "reaction.planet2.eta", ... */
const char *gw_planar_dof_name(const struct gw_planar *p, size_t i);
/* Natural frequencies at mean mesh stiffness, ascending; share as gw_model_modes. */
int gw_planar_modes(const struct gw_planar *p, double *hz, double *share);
int gw_planar_static(const struct gw_planar *p, double *q);
double gw_planar_step_s(const struct gw_planar *p);
int gw_planar_ratio(const struct gw_planar *p);          /* output samples per step */
double gw_planar_max_mode_hz(const struct gw_planar *p);
double gw_planar_kept_mode_hz(const struct gw_planar *p);
size_t gw_planar_factorisations(const struct gw_planar *p);
const struct gw_planar_geometry *gw_planar_geom(const struct gw_planar *p);
const struct gw_tvms *gw_planar_tvms(const struct gw_planar *p);
void gw_planar_tvms_at(const struct gw_planar *p, double t_s, double *k);
void gw_planar_state(const struct gw_planar *p, double *q, double *v, double *a);
/* Tests: replace the state (accelerations from the equations of motion at the current K), and
 * the total energy 1/2 v'Mv + 1/2 q'Kq - f'q at the last step's stiffness. */
int gw_planar_set_state(struct gw_planar *p, const double *q, const double *v);
double gw_planar_energy(const struct gw_planar *p);
/* Mesh deflections of stage s at q: d_sun[N], d_ring[N] (m). */
void gw_planar_mesh_deflections(const struct gw_planar *p, const double *q, int stage,
				double *d_sun, double *d_ring);

#endif
