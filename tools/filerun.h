/* A recording run through the analysis, for the commands (simrun.h does the same for a
 * simulated run): a WAV (or any libsndfile format) plus its sidecar, read as
 * volts, and the project's analysis (common/dsp/analysis.h) run over the whole file.
 *
 * Conventions are common/io/recording.h's (shared with the replay source): float files hold
 * volts, integer files +/-1.0 at full scale times [source] full_scale_v, non-finite samples
 * are read as 0 and counted; the sidecar (rec.wav -> rec.json), when there is one, replaces
 * the config's sensors and tacho. gw_filerun_spectrum keeps the power average of one
 * sensor's block order spectra and frequency spectra and, from the averaged order spectrum,
 * the sideband family levels (gw_metrics_families), so that a picture and `compare` show the
 * same numbers as the daemon's features, over the whole recording. */
#ifndef GW_FILERUN_H
#define GW_FILERUN_H

#include <stdbool.h>
#include <stdint.h>

#include "conf/config.h"
#include "dsp/analysis.h"
#include "dsp/metrics.h"
#include "io/recording.h"

struct gw_filerun {
	struct gw_config cfg;      /* effective: the sidecar's channel map when there is one */
	char path[4096];
	double rate_hz;
	int channels;
	int64_t frames;
	bool has_sidecar;
	char condition[64];        /* sidecar's, "" when unknown */
	uint64_t bad_samples;      /* non-finite samples read as 0, over every read */
	struct gw_recording *rec;
};

/* config: NULL for the default. 0 or an exit status with the message printed. */
int gw_filerun_open(const char *path, const char *config, struct gw_filerun *r);
void gw_filerun_close(struct gw_filerun *r);

/* Up to n frames of volts into buf (n * channels floats): frames read, 0 at the end, < 0 on a
 * read error. */
int64_t gw_filerun_read(struct gw_filerun *r, float *buf, int64_t n);
int gw_filerun_seek(struct gw_filerun *r, int64_t frame);

/* Messages of the functions below are "gearwatch COMMAND: ..." (gw_cli_who). */

/* Index into r->cfg.sensor of the sensor called name (NULL: the first), or with the message
 * printed: -ENOENT when no sensor has that name (the valid ones listed), -ENODEV when the
 * recording's map has no accelerometer at all. */
int gw_filerun_sensor(const struct gw_filerun *r, const char *name);

/* The exit status for a refusal of gw_filerun_sensor: a name the command line gave that the
 * recording lacks is a usage error, a map without an accelerometer a refused input. */
int gw_filerun_sensor_status(int refusal);

/* Push the whole recording (from the start) through an analysis with opts. 0 or an exit
 * status with the message printed. */
int gw_filerun_analyse(struct gw_filerun *r, const struct gw_analysis_opts *opts);

/* Run cfg's analysis over the recording file with the channel map of its sidecar when it has
 * one (cfg stays as it is): the baseline and diagnose commands. Before the first on_result,
 * *map holds the file's channel map and *rig a view of cfg's gearbox with it (valid while cfg
 * and *map are); the number of analysis blocks goes to *blocks (may be NULL). 0, or an exit
 * status with the message printed. */
int gw_filerun_analyze_file(const char *file, const struct gw_config *cfg,
			    struct gw_chanmap *map, struct gw_rig *rig,
			    void (*on_result)(const struct gw_analysis_result *r, void *user),
			    void *user, size_t *blocks);

struct gw_filerun_spectrum {
	const char *sensor;        /* the name looked for */
	size_t blocks;
	enum gw_shaft ref;
	double order_step;         /* reference orders per bin */
	size_t n_bins;
	double *amp;               /* power-averaged order spectrum, m/s^2 peak */
	size_t n_freq;
	double freq_step_hz;
	double *freq_amp;
	double ref_per_carrier;    /* reference orders per carrier order */
	double max_order;          /* highest analysed reference order */
	double rpm_mean;           /* input shaft, mean over the blocks */
	double tsa_rms;            /* mean over blocks with a TSA, 0 without */
	int n_mesh, n_sb;
	double mesh_amp[GW_MAX_MESH_HARMONICS];
	struct gw_sideband_family fam[GW_FAMILY_COUNT];
	/* accumulation */
	double *power, *fpower;
	double rpm_sum, tsa_sum;
	size_t tsa_blocks;
};

/* Analyse r and average sensor's spectra (opts: analysis options, NULL for the config's).
 * 0 or an exit status with the message printed; s is freed by gw_filerun_spectrum_free. */
int gw_filerun_spectrum(struct gw_filerun *r, const char *sensor, const struct gw_analysis_opts *opts,
			struct gw_filerun_spectrum *s);
void gw_filerun_spectrum_free(struct gw_filerun_spectrum *s);

#endif
