/* gearwatch.conf: the INI configuration shared by the daemon and the CLI.
 *
 * Parsed with inih. The parser is strict: an unknown section or key, a duplicate section or
 * key, a value of the wrong type or out of range, a missing required key, teeth that cannot
 * mesh or planets that cannot be equally spaced are all errors, reported as "FILE:LINE: what
 * was expected" in the caller's buffer. Every key has a documented default in
 * etc/gearwatch.conf except the required ones (sensor channel and sensitivity, tacho channel
 * and pulses per revolution). The library never prints. */
#ifndef GW_CONFIG_H
#define GW_CONFIG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/err.h"
#include "diag/diagnosis.h"
#include "dsp/analysis.h"
#include "dsp/kinematics.h"
#include "dsp/rig.h"
#include "io/can_decode.h"
#include "io/recording.h"
#include "io/sample_convert.h"
#include "io/sidecar.h"
#include "net/protocol.h"

#define GW_MAX_STREAM_CHANNELS 64

/* A list of numbers written "352 364 386" (blank or comma separated). */
#define GW_DLIST_MAX 16
struct gw_dlist {
	size_t n;
	double v[GW_DLIST_MAX];
};

/* [model] kind: which lumped-mass model the commands run (model/model.h, model/planar.h). */
enum gw_model_kind { GW_MODEL_TORSIONAL, GW_MODEL_PLANAR };
extern const char *const gw_model_kind_names[]; /* "torsional", "planar", NULL */

/* [model]: the lumped-mass model of both stages (model/model.h), SI units. */
struct gw_model_cfg {
	enum gw_model_kind kind;       /* planar (default) or torsional */
	double sun_inertia_kgm2, planet_inertia_kgm2, ring_inertia_kgm2, carrier_inertia_kgm2;
	double arm_inertia_kgm2;       /* loading arm on the test ring */
	double planet_mass_kg;
	double k_sp_min_n_per_m, k_sp_max_n_per_m, k_rp_min_n_per_m, k_rp_max_n_per_m;
	double sun_shaft_nm_per_rad, carrier_hub_nm_per_rad, motor_coupling_nm_per_rad;
	double ring_support_reaction_nm_per_rad, ring_support_test_nm_per_rad;
	double rayleigh_alpha_per_s, rayleigh_beta_s;
	double load_nm;
	double steps_per_mode_period;
	double spall_length_mm, spall_width_mm, spall_depth_mm;
	double crack_depth_mm, crack_angle_deg;
	double young_modulus_pa, poisson_ratio;
	double planet1_position_error_um; /* test stage, along the carrier's rotation */
};

/* [structure]: the transfer path from the gear forces to the ring sensors. */
struct gw_structure_cfg {
	struct gw_dlist mode_hz, mode_damping, mode_gain;
	double direct_gain, global_gain, planet_pass_gain, window_width_deg;
};

/* daemon settings (issue 5): the service's sections, one struct each */
enum gw_source_type { GW_SOURCE_REPLAY, GW_SOURCE_ALSA, GW_SOURCE_CAN, GW_SOURCE_CANDUMP };
const char *gw_source_type_name(enum gw_source_type t);

struct gw_daemon_cfg {
	char machine[GW_NAME_MAX];   /* topic suffix: alarm.<machine> */
	char user[64];               /* started as root: become this user (daemon/privdrop.h) */
};

struct gw_source_cfg {
	enum gw_source_type type;
	char path[4096];             /* replay: files separated by blanks; candump: the log */
	bool realtime;
	char device[256];            /* ALSA PCM name */
	int rate;                    /* Hz */
	int channels;
	enum gw_sample_format format;
	int period_frames, buffer_frames;
	char interface[32];          /* SocketCAN interface */
	int block_frames;            /* frames per acquisition block (ring slot) */
	int ring_blocks;             /* ring slots */
	int max_frames;              /* stop after this many frames, 0 = never */
	double full_scale_v;         /* volts at digital full scale for integer samples */
	enum gw_channel_map channel_map;
	char start_time[64];         /* replay, candump: ISO 8601 of the first frame; "" = the
				      * sidecar's or the file's time */
	int64_t start_ms;            /* start_time parsed (valid when start_time is set) */
};

struct gw_publish_cfg {
	char endpoint[256];
	double wait_for_subscriber_s;
	int hwm;                     /* messages queued per subscriber */
	double alarm_repeat_s;
	double status_interval_s;
	/* CURVE (issue 8): both files set = encrypted and authenticated, neither = plaintext */
	char curve_secret_key_file[4096];  /* the daemon's key pair (gearwatch keygen) */
	char curve_allowed_clients[4096];  /* client public keys, one a line */
	bool allow_plaintext_remote;       /* plaintext on a non-loopback endpoint is wanted */
};

/* [alarm.NAME]: threshold alarm on one named feature until the diagnosis replaces it. */
#define GW_MAX_ALARMS 32
#define GW_FEATURE_MAX 64
struct gw_alarm_cfg {
	char name[GW_NAME_MAX];
	char feature[GW_FEATURE_MAX];
	double alert, danger;        /* feature units, or dB over baseline when over_baseline */
	bool over_baseline;
	int persist_blocks;
	int line;
};

/* [capture]; [diagnosis] is diag/diagnosis.h's struct gw_diagnosis_cfg */
struct gw_capture_cfg {
	bool enabled;
	double pre_s, post_s;        /* raw samples kept before / written after an alarm */
	double quota_mb;             /* captures in the state directory stay under this */
};

/* [web]: gearwatch web, the dashboard server (tools/cmd_web.c, docs/dashboard.md). */
struct gw_web_cfg {
	char listen[128];                  /* HOST:PORT, [IPV6]:PORT (net/webreq.h) */
	char assets[4096];                 /* the page's files; "" = found beside the binary */
	char token_file[4096];             /* acknowledge's credential; "" = read-only page */
	char cert_file[4096], key_file[4096]; /* both: HTTPS */
	int max_clients;                   /* live (/events) clients at once */
	int max_connections, max_per_ip;   /* HTTP connections at once, in all and per address */
	int timeout_s;                     /* an idle connection is closed after this */
	char curve_server_key[4096];       /* the daemon's public key (CURVE publish port) */
	char curve_client_key[4096];       /* this server's key pair, listed by the daemon */
	bool allow_plaintext_remote;       /* HTTP without TLS on a non-loopback address */
};
/* [history]: the database of what was measured (common/io/history.h, daemon/history.h) */
struct gw_history_cfg {
	bool enabled;
	char path[4096];             /* relative: in [state] directory; "" = no history */
	double raw_days, minute_days, hour_days, spectra_days;   /* 0 = for ever */
	int spectra_count;           /* spectra kept per sensor, 0 = no limit */
	double spectra_all_hours;    /* every block's spectrum this long, then thinned to */
	double spectra_every_min;    /* one per this span (0: never thinned) */
	double max_mb;               /* pages in use, 0 = no bound */
	int batch_ms;                /* one transaction per batch_ms of messages */
};

/* gearwatch bridge (issue 16): [mqtt], [postgres], [bridge]. Only the bridge reads them;
 * gearwatchd accepts and ignores them, so that one file serves both. */
enum gw_mqtt_protocol { GW_MQTT_AUTO, GW_MQTT_V5, GW_MQTT_V311 };
struct gw_mqtt_cfg {
	char host[256];              /* "" = no MQTT uplink */
	int port;
	char site[64];               /* "" = the host name */
	char topic_prefix[128];
	char client_id[128];         /* "" = gearwatch-bridge-<site> */
	char username[128];
	char password_file[4096];
	char ca_file[4096], cert_file[4096], key_file[4096];
	int keepalive_s;
	int protocol;                /* enum gw_mqtt_protocol */
	int qos_levels, qos_features;
};

struct gw_postgres_cfg {
	char conninfo[1024];         /* "" = no historian */
	int batch_rows;
};

struct gw_bridge_cfg {
	char state_directory[4096];
	double spool_max_mb;
	char endpoints[2048];        /* blank-separated; "" = [publish] endpoint */
	char server_key_file[4096];  /* CURVE: the daemon's public key */
	char client_key_file[4096];  /* CURVE: the bridge's key pair */
	int hwm;                     /* ZeroMQ messages queued before the SUB socket drops */
	double status_interval_s;
};

struct gw_config {
	char path[4096];
	struct gw_gearbox gearbox;
	struct gw_sensor_cfg sensor[GW_MAX_SENSORS];
	size_t n_sensors;
	struct gw_tacho_cfg tacho;
	bool has_tacho;
	struct gw_analysis_cfg analysis; /* analysis sections (issue 4) */
	/* model settings (issue 3) go here */
	struct gw_model_cfg model;
	struct gw_structure_cfg structure;
	/* daemon settings (issue 5) go here */
	struct gw_daemon_cfg daemon;
	struct gw_source_cfg source;
	struct gw_can_cfg can;
	struct gw_publish_cfg publish;
	char baseline_path[4096];
	char state_directory[4096];
	struct gw_alarm_cfg alarm[GW_MAX_ALARMS];
	size_t n_alarms;
	/* diagnosis settings (issue 6) */
	struct gw_diagnosis_cfg diagnosis;
	char signatures_path[4096];
	struct gw_capture_cfg capture;
	struct gw_web_cfg web;
	struct gw_history_cfg history;
	/* bridge settings (issue 16) */
	struct gw_mqtt_cfg mqtt;
	struct gw_postgres_cfg postgres;
	struct gw_bridge_cfg bridge;
};

/* The history database's path: [history] path, in [state] directory when relative; "" when
 * the history is off (enabled = false or an empty path). */
void gw_config_history_path(const struct gw_config *cfg, char *out, size_t size);

/* Fill every key with its documented default (no sensors, no tacho). */
void gw_config_defaults(struct gw_config *cfg);

/* Load and validate path. 0 on success; a negative errno with err = "FILE:LINE: message"
 * (or "FILE: message" when no line applies) on failure, cfg then undefined. */
int gw_config_load(const char *path, struct gw_config *cfg, char err[GW_ERR_MAX]);

/* Same from a string (for tests and fuzzing); name stands for the file in messages. */
int gw_config_load_string(const char *text, const char *name, struct gw_config *cfg,
			  char err[GW_ERR_MAX]);

/* The rig cfg describes (its gearbox, sensors and tacho), for the analysis; it points into
 * cfg. */
static inline struct gw_rig gw_config_rig(const struct gw_config *cfg)
{
	return (struct gw_rig){ .gearbox = &cfg->gearbox, .sensor = cfg->sensor,
				.n_sensors = cfg->n_sensors,
				.tacho = cfg->has_tacho ? &cfg->tacho : NULL };
}

/* cfg's channel map ([sensor.NAME] and [tacho]), and cfg's replaced by map. */
void gw_config_get_map(const struct gw_config *cfg, struct gw_chanmap *map);
void gw_config_set_map(struct gw_config *cfg, const struct gw_chanmap *map);

/* The channel map of recording rec resolved against cfg's (gw_recording_map: the sidecar's,
 * by [source] channel_map unless mode says otherwise) into cfg, and checked against the
 * file's channels (gw_recording_check_map). 0 or negative errno with err. */
int gw_config_map_recording(struct gw_config *cfg, struct gw_recording *rec,
			    enum gw_channel_map mode, char err[GW_ERR_MAX]);
int gw_config_check_recording(const struct gw_config *cfg, const struct gw_recording *rec,
			      char err[GW_ERR_MAX]);

/* The sidecar that describes cfg's channels (gw_sidecar_from_rig). */
void gw_config_sidecar(const struct gw_config *cfg, double rate, struct gw_sidecar *s);

/* The volts at which cfg's samples clip, for the diagnosis' clipping check: [source]
 * full_scale_v for integer samples (a live source in an integer format; a replayed recording
 * of integers: integer_recording), INFINITY for float samples, which have no full scale. */
double gw_config_full_scale_v(const struct gw_config *cfg, bool integer_recording);

/* The signatures the diagnosis compares with: [signatures] path, else signatures.json beside
 * the configuration file when it is there to read, else "" (none). */
void gw_config_signatures_path(const struct gw_config *cfg, char *out, size_t size);

/* The sensor on channel, or NULL. */
const struct gw_sensor_cfg *gw_config_sensor_by_channel(const struct gw_config *cfg, int channel);


#endif
