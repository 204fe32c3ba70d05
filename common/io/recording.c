#include "recording.h"

#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/file.h"
#include "io/sidecar.h"

struct gw_recording {
	struct gw_recording_info info;
	SNDFILE *sf;
	float gain;                  /* full_scale_v for integer files, 1 for float */
};

int gw_recording_open(const char *path, double full_scale_v, struct gw_recording **out,
		      char err[GW_ERR_MAX])
{
	struct gw_recording *rec = calloc(1, sizeof *rec);
	SF_INFO sfi = { 0 };
	int sub;

	*out = NULL;
	if (!rec) {
		gw_errf(err, "%s: out of memory", path);
		return -ENOMEM;
	}
	rec->sf = sf_open(path, SFM_READ, &sfi);
	if (!rec->sf) {
		const int e = gw_file_readable(path);

		/* libsndfile's reason for a file it cannot open is "System error : ..." */
		gw_errf(err, "%s: cannot read as a recording: %s", path,
			e < 0 ? gw_file_error(e) : sf_strerror(NULL));
		free(rec);
		return -EINVAL;
	}
	sub = sfi.format & SF_FORMAT_SUBMASK;
	snprintf(rec->info.path, sizeof rec->info.path, "%s", path);
	rec->info.rate_hz = sfi.samplerate;
	rec->info.channels = sfi.channels;
	rec->info.frames = sfi.frames;
	rec->info.is_float = sub == SF_FORMAT_FLOAT || sub == SF_FORMAT_DOUBLE;
	rec->gain = rec->info.is_float ? 1.0f : (float)full_scale_v;
	*out = rec;
	return 0;
}

int gw_recording_map(struct gw_recording *rec, enum gw_channel_map mode, struct gw_chanmap *map,
		     char err[GW_ERR_MAX])
{
	struct gw_recording_info *in = &rec->info;
	char side[sizeof in->sidecar];
	struct gw_sidecar *sc;
	int r;

	in->sidecar[0] = in->condition[0] = '\0';
	if (mode == GW_MAP_CONFIG)
		return 0;
	if (gw_sidecar_path_for(in->path, side, sizeof side) < 0) {
		gw_errf(err, "%s: path too long for its sidecar", in->path);
		return -ENAMETOOLONG;
	}
	sc = malloc(sizeof *sc);
	if (!sc) {
		gw_errf(err, "%s: out of memory", side);
		return -ENOMEM;
	}
	r = gw_sidecar_read(side, sc, err);
	if (r == -ENOENT && mode == GW_MAP_AUTO) {
		r = 0;
		err[0] = '\0';
		goto out;
	}
	if (r < 0)
		goto out;
	if (fabs(sc->rate - in->rate_hz) > 1e-6 * in->rate_hz) {
		gw_errf(err, "%s: rate %g Hz but %s is at %d Hz", side, sc->rate,
			 in->path, in->rate_hz);
		r = -EINVAL;
		goto out;
	}
	if ((int)sc->n_channels != in->channels) {
		gw_errf(err, "%s: %zu channels but %s has %d", side, sc->n_channels,
			 in->path, in->channels);
		r = -EINVAL;
		goto out;
	}
	r = gw_sidecar_apply(sc, map, err);
	if (r < 0)
		goto out;
	snprintf(in->sidecar, sizeof in->sidecar, "%s", side);
	snprintf(in->condition, sizeof in->condition, "%s", sc->condition);
out:
	free(sc);
	return r;
}

int gw_recording_check_map(const struct gw_recording *rec, const struct gw_chanmap *map,
			   const char *from, char err[GW_ERR_MAX])
{
	const struct gw_recording_info *in = &rec->info;

	if (in->sidecar[0])
		from = in->sidecar;
	for (size_t i = 0; i < map->n_sensors; i++)
		if (map->sensor[i].channel >= in->channels) {
			gw_errf(err,
				 "%s has %d channel(s) but sensor '%s' is on channel %d (%s)",
				 in->path, in->channels, map->sensor[i].name, map->sensor[i].channel,
				 from);
			return -EINVAL;
		}
	if (!map->n_sensors || !map->has_tacho) {
		gw_errf(err, "%s: the channel map needs an accelerometer and a tacho",
			 from);
		return -EINVAL;
	}
	if (map->tacho.channel >= in->channels) {
		gw_errf(err, "%s has %d channel(s) but the tacho is on channel %d (%s)",
			 in->path, in->channels, map->tacho.channel, from);
		return -EINVAL;
	}
	return 0;
}

const struct gw_recording_info *gw_recording_info(const struct gw_recording *rec)
{
	return &rec->info;
}

int64_t gw_recording_read(struct gw_recording *rec, float *volts, int64_t n_frames,
			  uint64_t *bad_samples, char err[GW_ERR_MAX])
{
	sf_count_t got = sf_readf_float(rec->sf, volts, n_frames);
	size_t n;

	if (got <= 0) {
		if (sf_error(rec->sf)) {
			gw_errf(err, "%s: read error: %s", rec->info.path,
				 sf_strerror(rec->sf));
			return -EIO;
		}
		return 0;
	}
	n = (size_t)got * (size_t)rec->info.channels;
	/* a non-finite sample (all exponent bits set) is 0, the test and the choice without a
	 * branch, so that the loop is vector code; the gain in a local (volts may alias rec) */
	const float gain = rec->gain;

	for (size_t i0 = 0; i0 < n; i0 += 65536) {
		/* counted in 32 bits, as wide as the samples, within runs that cannot overflow */
		const size_t end = n - i0 < 65536 ? n : i0 + 65536;
		uint32_t bad = 0;

		for (size_t i = i0; i < end; i++) {
			const float v = volts[i];
			uint32_t bits;

			memcpy(&bits, &v, sizeof bits);
			const uint32_t nonfinite = (bits & 0x7f800000u) == 0x7f800000u;

			bad += nonfinite;
			volts[i] = (nonfinite ? 0.0f : v) * gain;
		}
		*bad_samples += bad;
	}
	return got;
}

int gw_recording_seek(struct gw_recording *rec, int64_t frame)
{
	return sf_seek(rec->sf, frame, SEEK_SET) < 0 ? -EINVAL : 0;
}

int gw_recording_start_ms(const struct gw_recording *rec, int64_t *ms, const char **from,
			  char err[GW_ERR_MAX])
{
	const struct gw_recording_info *in = &rec->info;
	char side[sizeof in->sidecar];
	struct gw_sidecar *sc = malloc(sizeof *sc);
	struct stat st;
	int r = 0;

	if (!sc)
		return -ENOMEM;
	if (gw_sidecar_path_for(in->path, side, sizeof side) == 0) {
		r = gw_sidecar_read(side, sc, err);
		if (r == 0 && sc->has_start) {
			*ms = sc->start_ms;
			*from = "sidecar start_time";
			goto out;
		}
		if (r < 0 && r != -ENOENT)
			goto out;
	}
	r = 0;
	err[0] = '\0';
	if (stat(in->path, &st) < 0) {
		r = -errno;
		gw_errf(err, "%s: %s", in->path, strerror(errno));
		goto out;
	}
	*ms = (int64_t)st.st_mtim.tv_sec * 1000 + st.st_mtim.tv_nsec / 1000000 -
	      (in->rate_hz > 0 ? (int64_t)llround((double)in->frames * 1000.0 / in->rate_hz) : 0);
	*from = "file time";
out:
	free(sc);
	return r;
}

void gw_recording_close(struct gw_recording *rec)
{
	if (!rec)
		return;
	sf_close(rec->sf);
	free(rec);
}
