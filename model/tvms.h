/* Time-varying mesh stiffness (TVMS) of the sun-planet and ring-planet meshes, with the
 * planet-1 spall and the sun-tooth crack.
 *
 * Square waves (docs/theory.md §4): a mesh is in double contact for the first (eps - 1) of every
 * mesh cycle, k_max, and in single contact for the rest, k_min; eps is the contact ratio
 * (gw_kin_contact_ratios). The phase is the nominal mesh-cycle count phi = Zr * carrier revs
 * (= Zs * sun revs relative to the carrier when the ring is held), so run-ups keep phase.
 * Planet n's meshes lag by gamma_sn, gamma_rn (gw_kin_mesh_phase): its sun mesh counts
 * c = phi - Zs n / N, its ring mesh c = phi + Zr n / N cycles.
 *
 * A tooth pair entering at cycle k stays in contact for eps cycles; while the damaged tooth's
 * pair is in contact over the defect, it loses a fraction `loss` of one pair's stiffness (k_min
 * in single contact, k_max / 2 in double contact):
 *   spall (planet 1, on S-P1 and R-P1): the lost contact width, loss = severity *
 *     min(1, spall_length / face_width), while the contact point crosses the spall's extent on
 *     the profile (spall_width, converted to roll length on the planet's involute and centred
 *     on the pitch point, itself taken at the middle of the contact). The ring-side contact of
 *     the same tooth comes floor(Zp / 2) mesh cycles after the sun-side one. The spall depth
 *     (mm) is far beyond the mesh deflection (um): contact is lost over the spall whatever it is.
 *     gw_tvms_init_ex (the planar model) instead puts the spall on one flank (default the ring
 *     side: R-P1 only), centres each mesh's window on that mesh's own pitch point, and scales
 *     the spall's length and profile extent by the severity: loss = min(1, severity *
 *     spall_length / face_width) over an extent of severity * spall_width, both saturating only
 *     when the spall covers the face and the whole contact.
 *   crack (one sun tooth, on S-Pn for every planet n): loss = 1 - k_cracked / k_healthy of the
 *     pair, averaged over the tooth's contact, from the potential-energy method (Tian 2004;
 *     Chaari et al. 2009): bending, shear and axial compliance of the sun tooth from the base
 *     circle (cantilever of involute section), Hertz contact, the planet tooth healthy. The
 *     crack of depth severity * crack_depth at crack_angle to the tooth centreline removes
 *     the section on its side up to the line through its tip parallel to the centreline
 *     (Tian's case 1); a crack reaching past the centreline is held at the centreline, or, with
 *     crack_through (the planar model), keeps going along its straight path: on the far side the
 *     section thins to the ligament between the line through its tip and the opposite flank,
 *     until the tip reaches the opposite flank at the root (gw_tvms_crack_through_mm: the tooth
 *     cut through, loss 1; deeper cracks stay there).
 * The seed's text has the crack lower R-P1; a sun crack cannot touch a ring mesh, so it does not.
 *
 * Every mesh is summarised by a 3-bit code (bit 0 double contact, bit 1 spall, bit 2 crack):
 * the stiffness is a function of the code, so K(t) takes few distinct values. */
#ifndef GW_TVMS_H
#define GW_TVMS_H

#include <stdbool.h>
#include <stdint.h>

#include "conf/config.h"

#define GW_TVMS_DOUBLE 1u
#define GW_TVMS_SPALL 2u
#define GW_TVMS_CRACK 4u

#define GW_TVMS_MAX_PLANETS 12

/* Which flank of planet 1's tooth the spall is on: the ring side lowers R-P1, the sun side S-P1,
 * both both. DEFAULT: the model's own (the torsional model both, the planar one the ring). */
enum gw_spall_flank { GW_FLANK_DEFAULT, GW_FLANK_RING, GW_FLANK_SUN, GW_FLANK_BOTH };

/* gw_tvms_init_ex's options beyond the severities. The zero value is gw_tvms_init's behaviour
 * (both flanks, the sun mesh's spall window for both meshes, no ring phase, severity scaling
 * only the lost width). */
struct gw_tvms_opts {
	double spall_severity, crack_severity;
	enum gw_spall_flank flank;
	bool size_scaling;       /* severity scales the spall's length, extent and depth */
	bool own_windows;        /* each mesh's window around its own pitch point */
	double pitch_sp, pitch_rp; /* own_windows: cycles from engagement to the pitch point */
	double ring_phase;       /* ring mesh cycles ahead of the sun mesh of the same planet */
	bool crack_through;      /* the crack goes on past the centreline to the opposite flank */
};

struct gw_tvms {
	int n_planets, zs, zp, zr;
	double sun_offset[GW_TVMS_MAX_PLANETS], ring_offset[GW_TVMS_MAX_PLANETS]; /* Zs n/N, Zr n/N */
	double eps_sp, eps_rp;
	double k_sp_min, k_sp_max, k_rp_min, k_rp_max;
	double spall_loss, crack_loss;       /* 0 = healthy */
	double spall_start, spall_end;       /* cycles after the damaged pair's engagement */
	double ring_spall_start, ring_spall_end; /* the same on the ring mesh */
	unsigned spall_meshes;               /* bit 0 the sun mesh S-P1, bit 1 the ring mesh R-P1 */
	double ring_phase;
	double crack_pair_n_per_m;           /* healthy pair stiffness by the PE method (info) */
};

/* 0, or -EINVAL with a reason in err. Severities >= 0 (1 = the seed's damage). */
int gw_tvms_init(struct gw_tvms *t, const struct gw_config *cfg, double spall_severity,
		 double crack_severity, char err[GW_ERR_MAX]);

/* With options (planar model): flank, per-mesh windows, size scaling, ring phase. */
int gw_tvms_init_ex(struct gw_tvms *t, const struct gw_config *cfg, const struct gw_tvms_opts *o,
		    char err[GW_ERR_MAX]);

/* Codes of the test stage's 2N meshes at mesh-cycle count phi: [0, N) sun meshes of planets
 * 1..N, [N, 2N) their ring meshes. Returns the codes packed 3 bits each: a unique key up to
 * 10 planets (6 N <= 62 bits), a fold of them beyond. */
uint64_t gw_tvms_codes(const struct gw_tvms *t, double phi, uint8_t *code);

/* Stiffness in N/m of a sun (ring = 0) or ring (ring = 1) mesh with this code. */
double gw_tvms_stiffness(const struct gw_tvms *t, int ring, unsigned code);

/* Mean stiffness of a healthy mesh over a cycle. */
double gw_tvms_mean(const struct gw_tvms *t, int ring);

/* Pair stiffness of the configured sun and planet teeth by the potential-energy method with a
 * sun-tooth crack of depth_mm (0 = healthy), averaged over the contact. N/m. */
double gw_tvms_pe_pair_stiffness(const struct gw_config *cfg, double depth_mm);

/* The mean loss 1 - k_cracked / k of that pair with a crack of depth_mm, held at the centreline
 * (through = false) or going on to the opposite flank (true). */
double gw_tvms_crack_loss(const struct gw_config *cfg, double depth_mm, bool through);

/* The crack depth (mm) at which the straight crack from the root at crack_angle_deg reaches the
 * opposite flank at the base circle: 2 h_root / sin(angle), h_root the root half-thickness. */
double gw_tvms_crack_through_mm(const struct gw_config *cfg);

#endif
