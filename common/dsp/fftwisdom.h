/* FFTW wisdom kept in a directory: the plans of the double (libfftw3) and single (libfftw3f)
 * precision planners, imported before any plan is made and exported after, so that a process
 * that has run before does not plan its FFTs again.
 *
 * Every plan in the project is made with FFTW_ESTIMATE, which chooses by a cost model and
 * never by timing; FFTW records those plans in its wisdom as well, and a plan rebuilt from
 * them is the same plan, so results are the same to the bit with or without the files. The
 * files must be the project's own: wisdom of a higher rigour (FFTW_MEASURE, fftw-wisdom(1))
 * for the same size would be taken by an FFTW_ESTIMATE planner too, and change results at
 * rounding level.
 *
 * Files: DIR/fftw-wisdom (double) and DIR/fftwf-wisdom (single), FFTW's own text format.
 * Each is replaced whole (a temporary file in DIR, fsync'd, renamed over it), so that a crash
 * or a second process never leaves a torn one; a file that cannot be used (unreadable,
 * corrupt, of another FFTW version or build) is reported, forgotten and replaced at the next
 * export, never a failure.
 *
 * FFTW's planner is not thread-safe: the caller makes these calls, and all its plans, in one
 * thread. */
#ifndef GW_DSP_FFTWISDOM_H
#define GW_DSP_FFTWISDOM_H

#include "base/err.h"

enum gw_fftwisdom_prec { GW_FFTWISDOM_DOUBLE, GW_FFTWISDOM_SINGLE, GW_FFTWISDOM_N };

#define GW_FFTWISDOM_FILE_DOUBLE "fftw-wisdom"
#define GW_FFTWISDOM_FILE_SINGLE "fftwf-wisdom"

struct gw_fftwisdom;

/* The wisdom files of directory dir (copied); nothing is read yet. */
int gw_fftwisdom_new(const char *dir, struct gw_fftwisdom **out);
void gw_fftwisdom_free(struct gw_fftwisdom *w);

/* The directory given to gw_fftwisdom_new. */
const char *gw_fftwisdom_dir(const struct gw_fftwisdom *w);

/* The file of precision p (DIR/NAME), for messages. */
const char *gw_fftwisdom_path(const struct gw_fftwisdom *w, enum gw_fftwisdom_prec p);

/* Import the file of precision p into that planner, before the planner's first plan.
 * Returns the number of wisdom entries imported (> 0), 0 when there is no file yet, or a
 * negative errno with msg saying what is wrong with the file (its path, why): the planner
 * then starts from no wisdom and the next gw_fftwisdom_export replaces the file. */
int gw_fftwisdom_import(struct gw_fftwisdom *w, enum gw_fftwisdom_prec p, char msg[GW_ERR_MAX]);

/* Export the planner's wisdom of precision p when it holds entries the file lacks (plans
 * made since the import or the last export). Returns the number of entries written (> 0),
 * 0 when nothing new was planned (the file is left alone), or a negative errno with msg. */
int gw_fftwisdom_export(struct gw_fftwisdom *w, enum gw_fftwisdom_prec p, char msg[GW_ERR_MAX]);

#endif
