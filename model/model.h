/* The lumped-mass torsional model of the two-stage back-to-back planetary rig, and the
 * simulated sensor channels (docs/theory.md §1, §3, §4; seed Eq. 1-9).
 *
 * Coordinates: per stage (0 = test, 1 = reaction) u = r * theta of carrier (r = centre
 * distance a), ring, sun and the N planets (r = base radii): 2 (3 + N) DOF, 12 for the rig.
 * Mesh deflections (Lin & Parker's torsional form):
 *   sun-planet n   d_sn = u_s - k_s u_c + u_pn,  k_s = (rb_s + rb_p) / a
 *   ring-planet n  d_rn = u_r - k_r u_c - u_pn,  k_r = (rb_r - rb_p) / a
 * (k_s, k_r are the cosines of the operating pressure angles: a rigid rotation strains no mesh,
 * even with the profile-shifted 16/24/65 teeth). M = diag(I_c/a^2 + N m_p, I_r/rb_r^2,
 * I_s/rb_s^2, I_p/rb_p^2...), the loading arm's inertia added to the test ring.
 * K_c: sun shaft between the suns, carrier hub between the carriers, ring supports to ground
 * (the reaction ring bolted, the test ring held only by the arm's dead weight, default 0),
 * the motor coupling from the reaction-side sun to a speed-controlled rotor (ground in
 * vibratory coordinates). The load torque acts on the test ring; it is self-equilibrated in
 * the loop, so the motor takes no static torque and the only mechanism (rigid-body) mode is
 * held by the coupling: no drift, no zero mode. C = alpha M + beta K_mean (Rayleigh).
 * K(t) = K_c + sum_meshes k_j(t) v_j v_j^T, k_j from model/tvms.h; the reaction stage has the
 * same mesh phases and no defect.
 *
 * Integration: Newmark average acceleration (model/newmark.h), step dt = output period / n_sub
 * with n_sub the smallest integer giving dt <= 1 / (steps_per_mode_period * f_max), f_max the
 * highest natural frequency. K(t) changes only at mesh-state transitions: the inverse of the
 * effective matrix is cached by the step's mesh states (model/tvms.h codes; a step in which a
 * mesh switches uses its time-weighted stiffness, the instant resolved to dt / 16).
 *
 * Sensors (docs/theory.md §4b): for each configured [sensor.NAME] at angle theta_k on the test ring
 *   x_k = global_gain * (test-ring tangential acceleration at the base circle)
 *       + planet_pass_gain * sum_n w(theta_c + 2 pi n / N - theta_k) * (F_rn - F_rn,static) / m_r
 * (w a Hann window of window_width_deg peaking as planet n passes the sensor, F_rn the ring
 * mesh force, m_r = I_r / rb_r^2), then the structural path and anti-alias filter
 * (model/structure.h) at the integration rate, decimated to the output rate, in volts via
 * sensitivity_mv_per_g, plus optional white noise. The tacho channel: 0/5 V pulses, high for
 * the first quarter of each 1/pulses_per_rev of the configured shaft, each sample the mean over
 * its interval (so edges carry sub-sample timing). Channels not configured are 0.
 * Channel order and count follow gw_config_sidecar().
 * With gw_sim_opts.model = GW_MODEL_PLANAR every function below runs the planar model of
 * model/planar.h instead (its sensors are accelerations of model coordinates; [structure] is
 * not used); the tacho, noise and channel layout are the same. */
#ifndef GW_MODEL_H
#define GW_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "conf/config.h"
#include "profile.h"
#include "tvms.h"

/* the larger of the torsional model's 2 (3 + 12) and the planar's 2 * 3 (3 + 6) */
#define GW_MODEL_MAX_DOF 54

enum gw_condition { GW_COND_HEALTHY, GW_COND_SPALL, GW_COND_CRACK, GW_COND_COMBINED };

/* enum gw_model_kind (conf/config.h, [model] kind): torsional, this header's 12-DOF model;
 * planar, model/planar.h (36 DOF, the default). */
/* "torsional" | "planar"; -EINVAL otherwise. */
int gw_model_kind_parse(const char *s, enum gw_model_kind *out);
const char *gw_model_kind_name(enum gw_model_kind k);

struct gw_planar_params;
struct gw_planar;

/* "healthy" | "spall" | "crack" | "combined"; -EINVAL otherwise. */
int gw_condition_parse(const char *s, enum gw_condition *out);
const char *gw_condition_name(enum gw_condition c);

struct gw_sim_opts {
	enum gw_condition condition;
	double spall_severity;   /* used by spall and combined; 1 = the seed's 20 x 3 x 2 mm */
	double crack_severity;   /* used by crack and combined; 1 = the seed's 5 mm at 70 deg */
	double load_nm;          /* NAN: [model] load_nm */
	double rate_hz;          /* output sample rate */
	double noise_g;          /* RMS white noise on every accelerometer channel, g */
	uint64_t seed;           /* of the noise */
	const struct gw_profile *profile; /* borrowed; must outlive the model */
	enum gw_model_kind model;
	enum gw_spall_flank spall_flank; /* DEFAULT: torsional both flanks, planar the ring side */
	const struct gw_planar_params *planar; /* planar: borrowed; NULL = built-in defaults */
};

/* healthy, severities 1, config load, 51200 Hz, no noise, seed 1, profile NULL (required),
 * the planar model with its built-in parameters ([model] kind's default: a caller with a
 * configuration takes cfg->model.kind). */
void gw_sim_opts_default(struct gw_sim_opts *o);

struct gw_model;

/* 0, or a negative errno with err set (bad options, unsupported gearbox, singular model). */
int gw_model_new(const struct gw_config *cfg, const struct gw_sim_opts *o,
		 struct gw_model **out, char err[GW_ERR_MAX]);
void gw_model_free(struct gw_model *m);

/* Frame width (channels per frame) and the time of the next frame. */
size_t gw_model_channels(const struct gw_model *m);
double gw_model_time_s(const struct gw_model *m);

/* Write the next `frames` frames, interleaved, volts. The first frame is t = 0. No allocation.
 * 0, or -ERANGE if the response is not finite (the caller's parameters make it unstable). */
int gw_model_run(struct gw_model *m, float *out, size_t frames);

/* Integration step, sub-steps per output sample, highest natural frequency. */
double gw_model_step_s(const struct gw_model *m);
int gw_model_substeps(const struct gw_model *m);
double gw_model_max_mode_hz(const struct gw_model *m);

size_t gw_model_dof(const struct gw_model *m);
/* Effective matrices inverted so far (distinct step states met, plus cache evictions). */
size_t gw_model_factorisations(const struct gw_model *m);
/* "test.carrier", "reaction.planet2", ... */
const char *gw_model_dof_name(const struct gw_model *m, size_t i);

/* Natural frequencies at mean mesh stiffness, ascending, hz[dof]; share[j * dof + i]: the
 * fraction of mode j's kinetic energy in DOF i (each row sums to 1). */
int gw_model_modes(const struct gw_model *m, double *hz, double *share);

/* Static deflection q (m) under the load at mean mesh stiffness, and the mesh deflections of
 * stage s (0 test, 1 reaction): d_sun[N], d_ring[N] (m). */
int gw_model_static(const struct gw_model *m, double *q);
void gw_model_mesh_deflections(const struct gw_model *m, const double *q, int stage,
			       double *d_sun, double *d_ring);

/* Mesh stiffness (N/m) of every mesh at time t: [test S-P1..N, test R-P1..N,
 * reaction S-P1..N, reaction R-P1..N]. */
void gw_model_tvms(const struct gw_model *m, double t_s, double *k);

/* The current state (m, m/s, m/s^2), dof values each; any pointer may be NULL. */
void gw_model_state(const struct gw_model *m, double *q, double *v, double *a);

/* The planar model inside m (its step, resampling ratio, geometry), NULL for the torsional. */
struct gw_planar *gw_model_planar(const struct gw_model *m);

#endif
