/* Condition indicators: time-domain statistics, gear metrics and sideband families.
 *
 * Time statistics (gw_metrics_moments_*): streaming sums, so that blocks of any size give the
 * same result. Kurtosis is the normalised fourth central moment (3 for Gaussian noise).
 *
 * Gear metrics (Lebold, McClintic, Campbell, Byington, Maynard 2000, "Review of vibration
 * analysis methods for gearbox diagnostics and prognostics"; MATLAB gearConditionMetrics),
 * with d the difference, r the residual, g the regular signal, N samples:
 *   FM0 = (max - min of the TSA) / sum of the mesh harmonics' peak amplitudes
 *   FM4 = N sum (d - mean d)^4 / (sum (d - mean d)^2)^2
 *   M6A = N^2 sum (d - mean)^6 / (sum (d - mean)^2)^3
 *   M8A = N^3 sum (d - mean)^8 / (sum (d - mean)^2)^4
 *   NA4 = N sum (r - mean r)^4 / (mean over the run so far of the residual variance * N)^2,
 *         i.e. the residual's fourth moment over the squared running-average variance
 *   ER  = RMS(d) / RMS(g)
 *   SER = sum of the n_sidebands sideband amplitudes each side of the first mesh harmonic
 *         (at +/- 1 shaft order steps) / amplitude of that harmonic
 *   SI  = (A(mesh - 1) + A(mesh + 1)) / 2
 *
 * Sideband families (docs/theory.md §3), in carrier orders o_c (multiply by the carrier's order
 * w.r.t. the reference shaft for the reference spectrum). For mesh harmonic m = 1..M and
 * sideband k = +/-1..+/-K:
 *   sun      m Zr + k Zr/Zs + j, j the integer of smallest |j| with (m Zr + j - k) a
 *            multiple of N (the planet phasing lets only these through; both when tied)
 *   planet   m Zr + k Zr/Zp + j, j = -1, 0, 1 (j = 0 alone for N = 1). A damaged planet is
 *            heard through its own window, so no phasing selects j (every j is a planet
 *            line); the strongest are j = +/-1: the dynamic load the damaged planet loses goes
 *            to the others (-1, +1/2, +1/2 of it for N = 3), a pattern whose planet-pass sum
 *            cancels at j = 0 (mod N) and not at j = +/-1 (the model shows j = +/-1 30-50 dB
 *            above j = 0); j = 0 stays for the planet heard alone (unequal load sharing)
 *   ring     m Zr + k N              (ring local fault order N for a held ring)
 *   pp       m Zr + j, j the k-th nonzero offset (by |j|, negative first) with (m Zr + j) a
 *            multiple of N: the planet-pass comb a ring sensor hears (63, 66, 60, 69 ...
 *            for 65 teeth and 3 planets)
 *
 * Reading the lines. Lines of the sun and planet combs are often one bin apart (for this rig
 * the sun-only lines sit at odd sixteenths of a carrier order, each between two planet-comb
 * lines at even 48ths), and a Hann window leaks a line about -6 dB into each neighbour bin:
 * a pure spall would read as a sun fault. An order-tracked block spans a whole number of
 * reference revolutions, so every carrier-synchronous line of a block of whole carrier
 * revolutions falls exactly on a bin, where the rectangular window leaks into no other bin.
 * So each line (and each mesh reference line) whose nominal order falls on a bin (within
 * 1e-3 bin) is read from the rectangular spectrum of the block, at that bin; any other line
 * (a block of a non-whole number of carrier revolutions, a gearbox whose combs are off the
 * grid) from the Hann spectrum, interpolated within half a bin (gw_ospec_peak).
 *
 * Local mesh reference of harmonic m: the strongest line of the mesh comb m Zr + j, integer
 * |j| <= N (the planet-pass comb around the harmonic). A ring sensor's windowed path cancels
 * the mesh line m Zr itself unless m Zr is a multiple of N (docs/theory.md §3: for 65 teeth and 3
 * planets the strongest lines are 63 and 66), so the exact order m Zr is no reference; real
 * rigs, whose global path keeps m Zr, get the larger of the two. A(m Zr) is still reported.
 *
 * Shared lines: a line is shared when another family could put a line in its bin (on-bin
 * reading) or within 1.5 bins (Hann reading: a Hann line leaks into its neighbour bins but not
 * two away): for the sun and planet combs any m Zr + k Zr/Zs + j (resp. k Zr/Zp), 1 <= |k| <=
 * K, j any integer (a damaged planet is heard through its window at every j, and the sun's j
 * selection is ignored here to err on the safe side; 2 Zr/Zs = 3 Zr/Zp for this rig), for the
 * ring and pp families their listed lines. A family's exclusive level uses only its lines that
 * are not shared.
 *
 * Levels: each line's peak amplitude, in dB re the local mesh reference of its harmonic and
 * re the TSA RMS; the family energy sqrt(sum A^2) in dB re sqrt(sum over m of the mesh
 * references squared) and re the TSA RMS. */
#ifndef GW_METRICS_H
#define GW_METRICS_H

#include <stdbool.h>
#include <stddef.h>

#include "dsp/kinematics.h"

struct gw_metrics_moments {
	double n, sum, sum2, sum3, sum4, max_abs;
};
void gw_metrics_moments_init(struct gw_metrics_moments *m);
void gw_metrics_moments_add(struct gw_metrics_moments *m, const float *x, size_t n);
void gw_metrics_moments_merge(struct gw_metrics_moments *m, const struct gw_metrics_moments *o);

struct gw_time_stats {
	double mean, rms, peak, crest, kurtosis;   /* rms and peak about zero, in input units */
};
void gw_metrics_time_stats(const struct gw_metrics_moments *m, struct gw_time_stats *s);

/* Normalised moments of a double signal about its mean: returns sum (x - mean)^p / N and the
 * variance. */
double gw_metrics_central_moment(const double *x, size_t n, int p, double *variance);

struct gw_gear_metrics {
	double fm0, fm4, na4, m6a, m8a, er, ser, si;
	double tsa_rms, regular_rms, residual_rms, difference_rms;
};

/* tsa, regular, residual, difference: spr samples each; amp: TSA amplitude spectrum
 * (spr/2 + 1, bin = shaft order). residual_var_avg: the running average residual variance
 * (NA4's denominator) including this record. */
void gw_metrics_gear(const double *tsa, const double *regular, const double *residual,
			  const double *difference, const double *amp, size_t spr, int mesh_order,
			  int n_sidebands, double residual_var_avg, struct gw_gear_metrics *g);

enum gw_family { GW_FAMILY_SUN, GW_FAMILY_PLANET, GW_FAMILY_RING, GW_FAMILY_PP,
		 GW_FAMILY_COUNT };
const char *gw_family_name(enum gw_family f); /* "sun", "planet", "ring", "pp" */

#define GW_MAX_MESH_HARMONICS 4
#define GW_MAX_SIDEBANDS 6
#define GW_FAMILY_MAX_LINES (GW_MAX_MESH_HARMONICS * 2 * GW_MAX_SIDEBANDS * 3)

struct gw_sideband_line {
	double carrier_order;  /* nominal, carrier orders */
	int m, k, j;           /* mesh harmonic, sideband index, window offset */
	double amp;            /* peak amplitude, input units */
	double db_re_mesh;     /* 20 log10(amp / local mesh reference of harmonic m) */
	double db_re_tsa;      /* 20 log10(amp / TSA RMS) */
	bool shared;           /* another family can put a line in its bin (above) */
	bool on_bin;           /* read from the rectangular spectrum, leakage-free */
};

struct gw_sideband_family {
	enum gw_family family;
	size_t n_lines;
	struct gw_sideband_line line[GW_FAMILY_MAX_LINES];
	double energy;          /* sqrt(sum amp^2) over all lines */
	double db_re_mesh;      /* energy re sqrt(sum_m mesh reference_m^2) */
	double db_re_tsa;       /* energy re TSA RMS */
	double excl_db_re_mesh; /* same over the lines not shared */
};

/* Nominal lines of family f (carrier orders, m, k, j), for M mesh harmonics and K sidebands
 * each side; returns how many (<= GW_FAMILY_MAX_LINES). Lines at or below 0 are skipped. */
size_t gw_metrics_family_lines(const struct gw_gearbox *g, enum gw_family f, int n_mesh, int n_sb,
			    struct gw_sideband_line *lines);

/* The spectra of one frame that the families are read from. */
struct gw_family_spectrum {
	const double *hann;     /* gw_ospec_amplitude */
	const double *rect;     /* gw_ospec_amplitude_rect of the same frame; NULL: Hann only */
	size_t n_bins;
	double bins_per_order;  /* bins per reference order (revolutions in the frame) */
	double ref_per_carrier; /* reference order = carrier order * ref_per_carrier (1 for the
				 * carrier, Zs / (Zs + Zr) for the input of a held-ring stage) */
};

/* The mesh lines of harmonics 1..GW_MAX_MESH_HARMONICS (0 beyond n_mesh). */
struct gw_mesh_lines {
	double gmf_amp[GW_MAX_MESH_HARMONICS];   /* A(m Zr) */
	double ref_amp[GW_MAX_MESH_HARMONICS];   /* local reference: max A(m Zr + j), |j| <= N */
	double ref_order[GW_MAX_MESH_HARMONICS]; /* its carrier order */
};

/* Fill the mesh lines and every family's levels (K = n_sb sidebands each side of n_mesh
 * harmonics), as described above. */
void gw_metrics_families_read(const struct gw_gearbox *g, const struct gw_family_spectrum *s,
			      int n_mesh, int n_sb, double tsa_rms, struct gw_mesh_lines *mesh,
			      struct gw_sideband_family fam[GW_FAMILY_COUNT]);

/* The same from a Hann spectrum alone (bin spacing 1 / bins_per_order reference orders);
 * mesh_amp[m-1] receives A(m Zr) (0 beyond n_mesh). */
void gw_metrics_families(const struct gw_gearbox *g, const double *amp, size_t n_bins,
		      double bins_per_order, double ref_per_carrier, int n_mesh, int n_sb,
		      double tsa_rms, double *mesh_amp,
			 struct gw_sideband_family fam[GW_FAMILY_COUNT]);

/* dB of a ratio, with a floor (-300 dB) for zeros. */
double gw_metrics_db(double num, double den);

#endif
