#include "config.h"

#include "base/clock.h"

#include <ctype.h>
#include <errno.h>
#include <ini.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/file.h"
#include "net/webreq.h"

/* Sections and keys are tables so that adding a key is one row here, one field in config.h
 * and one documented line in etc/gearwatch.conf. */

enum key_type { KEY_INT, KEY_DOUBLE, KEY_MEMBER, KEY_SHAFT, KEY_STRING, KEY_BOOL, KEY_ENUM,
		KEY_CANID, KEY_DLIST };

enum section_id {
	SEC_GEARBOX,
	SEC_SENSOR,
	SEC_TACHO,
	SEC_ANALYSIS, /* analysis sections (issue 4) */
	/* model sections (issue 3) go here */
	SEC_MODEL,
	SEC_STRUCTURE,
	/* daemon sections (issue 5) go here */
	SEC_DAEMON,
	SEC_SOURCE,
	SEC_CAN,
	SEC_PUBLISH,
	SEC_BASELINE,
	SEC_STATE,
	SEC_ALARM,
	/* diagnosis sections (issue 6) */
	SEC_DIAGNOSIS,
	SEC_SIGNATURES,
	SEC_CAPTURE,
	SEC_WEB,
	SEC_HISTORY,
	/* bridge sections (issue 16) */
	SEC_MQTT,
	SEC_POSTGRES,
	SEC_BRIDGE,
	SEC_COUNT
};

struct section_desc {
	const char *name;   /* "gearbox", or the prefix "sensor" of [sensor.NAME] */
	bool named;         /* [name.NAME], several instances */
};

static const struct section_desc sections[SEC_COUNT] = {
	[SEC_GEARBOX] = { "gearbox", false },
	[SEC_SENSOR] = { "sensor", true },
	[SEC_TACHO] = { "tacho", false },
	[SEC_ANALYSIS] = { "analysis", false }, /* analysis sections (issue 4) */
	/* model sections (issue 3) go here */
	[SEC_MODEL] = { "model", false },
	[SEC_STRUCTURE] = { "structure", false },
	/* daemon sections (issue 5) go here */
	[SEC_DAEMON] = { "daemon", false },
	[SEC_SOURCE] = { "source", false },
	[SEC_CAN] = { "can", false },
	[SEC_PUBLISH] = { "publish", false },
	[SEC_BASELINE] = { "baseline", false },
	[SEC_STATE] = { "state", false },
	[SEC_ALARM] = { "alarm", true },
	[SEC_DIAGNOSIS] = { "diagnosis", false },
	[SEC_SIGNATURES] = { "signatures", false },
	[SEC_CAPTURE] = { "capture", false },
	[SEC_WEB] = { "web", false },
	[SEC_HISTORY] = { "history", false },
	[SEC_MQTT] = { "mqtt", false },
	[SEC_POSTGRES] = { "postgres", false },
	[SEC_BRIDGE] = { "bridge", false },
};

struct key_desc {
	enum section_id section;
	const char *name;
	enum key_type type;
	size_t offset;      /* in the section's struct */
	size_t size;        /* KEY_STRING buffer size */
	double min, max;
	bool required;
};

#define GB(field) offsetof(struct gw_gearbox, field)
#define SN(field) offsetof(struct gw_sensor_cfg, field)
#define TC(field) offsetof(struct gw_tacho_cfg, field)
#define MD(field) offsetof(struct gw_model_cfg, field)
#define ST(field) offsetof(struct gw_structure_cfg, field)
#define DM(field) offsetof(struct gw_daemon_cfg, field)
#define SR(field) offsetof(struct gw_source_cfg, field)
#define CN(field) offsetof(struct gw_can_cfg, field)
#define PB(field) offsetof(struct gw_publish_cfg, field)
#define AL(field) offsetof(struct gw_alarm_cfg, field)
#define DG(field) offsetof(struct gw_diagnosis_cfg, field)
#define CP(field) offsetof(struct gw_capture_cfg, field)
#define WB(field) offsetof(struct gw_web_cfg, field)
#define HI(field) offsetof(struct gw_history_cfg, field)
#define MQ(field) offsetof(struct gw_mqtt_cfg, field)
#define PG(field) offsetof(struct gw_postgres_cfg, field)
#define BR(field) offsetof(struct gw_bridge_cfg, field)
#define STR(type, field) sizeof(((type *)0)->field)

static const char *const source_types[] = { "replay", "alsa", "can", "candump", NULL };
static const char *const channel_maps[] = { "auto", "config", "sidecar", NULL };
static const char *const mqtt_protocols[] = { "auto", "5", "3.1.1", NULL };
const char *const gw_model_kind_names[] = { "torsional", "planar", NULL };
#define AN(field) offsetof(struct gw_analysis_cfg, field)

static const struct key_desc keys[] = {
	{ SEC_GEARBOX, "sun_teeth", KEY_INT, GB(zs), 0, 6, 1000, false },
	{ SEC_GEARBOX, "planet_teeth", KEY_INT, GB(zp), 0, 6, 1000, false },
	{ SEC_GEARBOX, "ring_teeth", KEY_INT, GB(zr), 0, 10, 3000, false },
	{ SEC_GEARBOX, "planets", KEY_INT, GB(n_planets), 0, 1, 12, false },
	{ SEC_GEARBOX, "module_mm", KEY_DOUBLE, GB(module_mm), 0, 0.1, 100, false },
	{ SEC_GEARBOX, "pressure_angle_deg", KEY_DOUBLE, GB(pressure_angle_deg), 0, 10, 40, false },
	{ SEC_GEARBOX, "addendum_coeff", KEY_DOUBLE, GB(addendum_coeff), 0, 0.5, 1.5, false },
	{ SEC_GEARBOX, "shift_sun", KEY_DOUBLE, GB(shift_sun), 0, -1, 1, false },
	{ SEC_GEARBOX, "shift_planet", KEY_DOUBLE, GB(shift_planet), 0, -1, 1, false },
	{ SEC_GEARBOX, "shift_ring", KEY_DOUBLE, GB(shift_ring), 0, -1, 1, false },
	{ SEC_GEARBOX, "face_width_mm", KEY_DOUBLE, GB(face_width_mm), 0, 1, 1000, false },
	{ SEC_GEARBOX, "held", KEY_MEMBER, GB(held), 0, 0, 0, false },
	{ SEC_GEARBOX, "input", KEY_MEMBER, GB(input), 0, 0, 0, false },

	{ SEC_SENSOR, "channel", KEY_INT, SN(channel), 0, 0, 255, true },
	{ SEC_SENSOR, "sensitivity_mv_per_g", KEY_DOUBLE, SN(sensitivity_mv_per_g), 0, 0.01, 1e5, true },
	{ SEC_SENSOR, "angle_deg", KEY_DOUBLE, SN(angle_deg), 0, -360, 360, false },

	{ SEC_TACHO, "channel", KEY_INT, TC(channel), 0, 0, 255, true },
	{ SEC_TACHO, "pulses_per_rev", KEY_INT, TC(pulses_per_rev), 0, 1, 100000, true },
	{ SEC_TACHO, "shaft", KEY_SHAFT, TC(shaft), 0, 0, 0, false },
	{ SEC_TACHO, "threshold_v", KEY_DOUBLE, TC(threshold_v), 0, -100, 100, false },
	{ SEC_TACHO, "hysteresis_v", KEY_DOUBLE, TC(hysteresis_v), 0, 0, 100, false },

	/* analysis keys (issue 4) */
	{ SEC_ANALYSIS, "reference", KEY_SHAFT, AN(reference), 0, 0, 0, false },
	{ SEC_ANALYSIS, "block_carrier_revs", KEY_DOUBLE, AN(block_carrier_revs), 0, 2, 10000, false },
	{ SEC_ANALYSIS, "block_hop_carrier_revs", KEY_DOUBLE, AN(block_hop_carrier_revs), 0, 0, 10000, false },
	{ SEC_ANALYSIS, "speed_fallback", KEY_ENUM, AN(speed_fallback), 0, 0, 0, false },
	{ SEC_ANALYSIS, "sweep_blocks", KEY_BOOL, AN(sweep_blocks), 0, 0, 0, false },
	{ SEC_ANALYSIS, "sweep_min_carrier_revs", KEY_DOUBLE, AN(sweep_min_carrier_revs), 0, 2, 10000, false },
	{ SEC_ANALYSIS, "nominal_rpm", KEY_DOUBLE, AN(nominal_rpm), 0, 0, 1e5, false },
	{ SEC_ANALYSIS, "max_order", KEY_DOUBLE, AN(max_order), 0, 0, 10000, false },
	{ SEC_ANALYSIS, "samples_per_rev", KEY_INT, AN(samples_per_rev), 0, 0, 65536, false },
	{ SEC_ANALYSIS, "mesh_harmonics", KEY_INT, AN(mesh_harmonics), 0, 1, 4, false },
	{ SEC_ANALYSIS, "sidebands", KEY_INT, AN(sidebands), 0, 1, 6, false },
	{ SEC_ANALYSIS, "history_s", KEY_DOUBLE, AN(history_s), 0, 0.5, 60, false },
	/* the levels every interval (dsp/levels.h) */
	{ SEC_ANALYSIS, "levels_interval_s", KEY_DOUBLE, AN(levels.interval_s), 0, 0.1, 60, false },
	{ SEC_ANALYSIS, "stopped_rpm", KEY_DOUBLE, AN(levels.stopped_rpm), 0, 1, 1e5, false },
	{ SEC_ANALYSIS, "steady_band_pct", KEY_DOUBLE, AN(levels.steady_band_pct), 0, 0.01, 100, false },
	{ SEC_ANALYSIS, "state_dwell_s", KEY_DOUBLE, AN(levels.state_dwell_s), 0, 0.2, 600, false },
	{ SEC_ANALYSIS, "ramp_rpm_per_s", KEY_DOUBLE, AN(levels.ramp_rpm_per_s), 0, 0.01, 1e5, false },

	/* model keys (issue 3) go here */
	{ SEC_MODEL, "kind", KEY_ENUM, MD(kind), 0, 0, 0, false },
	{ SEC_MODEL, "sun_inertia_kgm2", KEY_DOUBLE, MD(sun_inertia_kgm2), 0, 1e-7, 1e3, false },
	{ SEC_MODEL, "planet_inertia_kgm2", KEY_DOUBLE, MD(planet_inertia_kgm2), 0, 1e-7, 1e3, false },
	{ SEC_MODEL, "ring_inertia_kgm2", KEY_DOUBLE, MD(ring_inertia_kgm2), 0, 1e-7, 1e3, false },
	{ SEC_MODEL, "carrier_inertia_kgm2", KEY_DOUBLE, MD(carrier_inertia_kgm2), 0, 1e-7, 1e3, false },
	{ SEC_MODEL, "arm_inertia_kgm2", KEY_DOUBLE, MD(arm_inertia_kgm2), 0, 0, 1e4, false },
	{ SEC_MODEL, "planet_mass_kg", KEY_DOUBLE, MD(planet_mass_kg), 0, 1e-3, 1e3, false },
	{ SEC_MODEL, "k_sp_min_n_per_m", KEY_DOUBLE, MD(k_sp_min_n_per_m), 0, 1e5, 1e11, false },
	{ SEC_MODEL, "k_sp_max_n_per_m", KEY_DOUBLE, MD(k_sp_max_n_per_m), 0, 1e5, 1e11, false },
	{ SEC_MODEL, "k_rp_min_n_per_m", KEY_DOUBLE, MD(k_rp_min_n_per_m), 0, 1e5, 1e11, false },
	{ SEC_MODEL, "k_rp_max_n_per_m", KEY_DOUBLE, MD(k_rp_max_n_per_m), 0, 1e5, 1e11, false },
	{ SEC_MODEL, "sun_shaft_nm_per_rad", KEY_DOUBLE, MD(sun_shaft_nm_per_rad), 0, 1, 1e10, false },
	{ SEC_MODEL, "carrier_hub_nm_per_rad", KEY_DOUBLE, MD(carrier_hub_nm_per_rad), 0, 1, 1e10, false },
	{ SEC_MODEL, "motor_coupling_nm_per_rad", KEY_DOUBLE, MD(motor_coupling_nm_per_rad), 0, 1, 1e10, false },
	{ SEC_MODEL, "ring_support_reaction_nm_per_rad", KEY_DOUBLE, MD(ring_support_reaction_nm_per_rad), 0, 1, 1e11, false },
	{ SEC_MODEL, "ring_support_test_nm_per_rad", KEY_DOUBLE, MD(ring_support_test_nm_per_rad), 0, 0, 1e11, false },
	{ SEC_MODEL, "rayleigh_alpha_per_s", KEY_DOUBLE, MD(rayleigh_alpha_per_s), 0, 0, 1e4, false },
	{ SEC_MODEL, "rayleigh_beta_s", KEY_DOUBLE, MD(rayleigh_beta_s), 0, 0, 1e-2, false },
	{ SEC_MODEL, "load_nm", KEY_DOUBLE, MD(load_nm), 0, -1e6, 1e6, false },
	{ SEC_MODEL, "steps_per_mode_period", KEY_DOUBLE, MD(steps_per_mode_period), 0, 4, 1000, false },
	{ SEC_MODEL, "spall_length_mm", KEY_DOUBLE, MD(spall_length_mm), 0, 0, 1000, false },
	{ SEC_MODEL, "spall_width_mm", KEY_DOUBLE, MD(spall_width_mm), 0, 0, 100, false },
	{ SEC_MODEL, "spall_depth_mm", KEY_DOUBLE, MD(spall_depth_mm), 0, 0, 100, false },
	{ SEC_MODEL, "crack_depth_mm", KEY_DOUBLE, MD(crack_depth_mm), 0, 0, 100, false },
	{ SEC_MODEL, "crack_angle_deg", KEY_DOUBLE, MD(crack_angle_deg), 0, 1, 89, false },
	{ SEC_MODEL, "young_modulus_pa", KEY_DOUBLE, MD(young_modulus_pa), 0, 1e9, 1e13, false },
	{ SEC_MODEL, "poisson_ratio", KEY_DOUBLE, MD(poisson_ratio), 0, 0, 0.49, false },
	{ SEC_MODEL, "planet1_position_error_um", KEY_DOUBLE, MD(planet1_position_error_um), 0, -100, 100, false },

	{ SEC_STRUCTURE, "mode_hz", KEY_DLIST, ST(mode_hz), 0, 1, 1e5, false },
	{ SEC_STRUCTURE, "mode_damping", KEY_DLIST, ST(mode_damping), 0, 1e-4, 1, false },
	{ SEC_STRUCTURE, "mode_gain", KEY_DLIST, ST(mode_gain), 0, 0, 1e4, false },
	{ SEC_STRUCTURE, "direct_gain", KEY_DOUBLE, ST(direct_gain), 0, 0, 1e4, false },
	{ SEC_STRUCTURE, "global_gain", KEY_DOUBLE, ST(global_gain), 0, 0, 1e4, false },
	{ SEC_STRUCTURE, "planet_pass_gain", KEY_DOUBLE, ST(planet_pass_gain), 0, 0, 1e4, false },
	{ SEC_STRUCTURE, "window_width_deg", KEY_DOUBLE, ST(window_width_deg), 0, 1, 360, false },

	/* daemon keys (issue 5) go here */
	{ SEC_DAEMON, "machine", KEY_STRING, DM(machine), STR(struct gw_daemon_cfg, machine), 0, 0, false },
	{ SEC_DAEMON, "user", KEY_STRING, DM(user), STR(struct gw_daemon_cfg, user), 0, 0, false },

	{ SEC_SOURCE, "type", KEY_ENUM, SR(type), 0, 0, 0, false },
	{ SEC_SOURCE, "path", KEY_STRING, SR(path), STR(struct gw_source_cfg, path), 0, 0, false },
	{ SEC_SOURCE, "realtime", KEY_BOOL, SR(realtime), 0, 0, 0, false },
	{ SEC_SOURCE, "device", KEY_STRING, SR(device), STR(struct gw_source_cfg, device), 0, 0, false },
	{ SEC_SOURCE, "rate", KEY_INT, SR(rate), 0, 1000, 1000000, false },
	{ SEC_SOURCE, "channels", KEY_INT, SR(channels), 0, 1, GW_MAX_STREAM_CHANNELS, false },
	{ SEC_SOURCE, "format", KEY_ENUM, SR(format), 0, 0, 0, false },
	{ SEC_SOURCE, "period_frames", KEY_INT, SR(period_frames), 0, 16, 1 << 20, false },
	{ SEC_SOURCE, "buffer_frames", KEY_INT, SR(buffer_frames), 0, 32, 1 << 22, false },
	{ SEC_SOURCE, "interface", KEY_STRING, SR(interface), 16, 0, 0, false },
	{ SEC_SOURCE, "block_frames", KEY_INT, SR(block_frames), 0, 64, 1 << 20, false },
	{ SEC_SOURCE, "ring_blocks", KEY_INT, SR(ring_blocks), 0, 2, 4096, false },
	{ SEC_SOURCE, "max_frames", KEY_INT, SR(max_frames), 0, 0, INT_MAX, false },
	{ SEC_SOURCE, "full_scale_v", KEY_DOUBLE, SR(full_scale_v), 0, 1e-6, 1e6, false },
	{ SEC_SOURCE, "channel_map", KEY_ENUM, SR(channel_map), 0, 0, 0, false },
	{ SEC_SOURCE, "start_time", KEY_STRING, SR(start_time), STR(struct gw_source_cfg, start_time), 0, 0, false },

	{ SEC_CAN, "accel_id", KEY_CANID, CN(accel_id), 0, 0, 0, false },
	{ SEC_CAN, "tacho_id", KEY_CANID, CN(tacho_id), 0, 0, 0, false },
	{ SEC_CAN, "accel_channels", KEY_INT, CN(accel_channels), 0, 1, 31, false },
	{ SEC_CAN, "sample_bytes", KEY_INT, CN(sample_bytes), 0, 2, 4, false },
	{ SEC_CAN, "byte_order", KEY_ENUM, CN(byte_order), 0, 0, 0, false },
	{ SEC_CAN, "lsb_v", KEY_DOUBLE, CN(lsb_v), 0, 1e-12, 1e3, false },
	{ SEC_CAN, "tacho_mode", KEY_ENUM, CN(tacho_mode), 0, 0, 0, false },
	{ SEC_CAN, "tacho_high_v", KEY_DOUBLE, CN(tacho_high_v), 0, -100, 100, false },
	{ SEC_CAN, "pulse_width_frames", KEY_INT, CN(pulse_width_frames), 0, 1, 100000, false },

	{ SEC_PUBLISH, "endpoint", KEY_STRING, PB(endpoint), STR(struct gw_publish_cfg, endpoint), 0, 0, false },
	{ SEC_PUBLISH, "wait_for_subscriber", KEY_DOUBLE, PB(wait_for_subscriber_s), 0, 0, 3600, false },
	{ SEC_PUBLISH, "hwm", KEY_INT, PB(hwm), 0, 1, 1000000, false },
	{ SEC_PUBLISH, "alarm_repeat_s", KEY_DOUBLE, PB(alarm_repeat_s), 0, 0.1, 86400, false },
	{ SEC_PUBLISH, "status_interval_s", KEY_DOUBLE, PB(status_interval_s), 0, 0.1, 86400, false },
	{ SEC_PUBLISH, "curve_secret_key_file", KEY_STRING, PB(curve_secret_key_file), STR(struct gw_publish_cfg, curve_secret_key_file), 0, 0, false },
	{ SEC_PUBLISH, "curve_allowed_clients", KEY_STRING, PB(curve_allowed_clients), STR(struct gw_publish_cfg, curve_allowed_clients), 0, 0, false },
	{ SEC_PUBLISH, "allow_plaintext_remote", KEY_BOOL, PB(allow_plaintext_remote), 0, 0, 0, false },

	{ SEC_BASELINE, "path", KEY_STRING, 0, STR(struct gw_config, baseline_path), 0, 0, false },
	{ SEC_STATE, "directory", KEY_STRING, 0, STR(struct gw_config, state_directory), 0, 0, false },

	{ SEC_ALARM, "feature", KEY_STRING, AL(feature), STR(struct gw_alarm_cfg, feature), 0, 0, true },
	{ SEC_ALARM, "alert", KEY_DOUBLE, AL(alert), 0, -1e12, 1e12, true },
	{ SEC_ALARM, "danger", KEY_DOUBLE, AL(danger), 0, -1e12, 1e12, true },
	{ SEC_ALARM, "over_baseline", KEY_BOOL, AL(over_baseline), 0, 0, 0, false },
	{ SEC_ALARM, "persist_blocks", KEY_INT, AL(persist_blocks), 0, 1, 1000, false },

	/* diagnosis keys (issue 6) */
	{ SEC_DIAGNOSIS, "min_rpm", KEY_DOUBLE, DG(min_rpm), 0, 0, 1e5, false },
	{ SEC_DIAGNOSIS, "max_rpm_per_s", KEY_DOUBLE, DG(max_rpm_per_s), 0, 0.01, 1e6, false },
	{ SEC_DIAGNOSIS, "alert_z", KEY_DOUBLE, DG(alert_z), 0, 0.5, 1e4, false },
	{ SEC_DIAGNOSIS, "danger_z", KEY_DOUBLE, DG(danger_z), 0, 0.5, 1e4, false },
	{ SEC_DIAGNOSIS, "danger_severity", KEY_DOUBLE, DG(danger_severity), 0, 0, 100, false },
	{ SEC_DIAGNOSIS, "hysteresis_z", KEY_DOUBLE, DG(hysteresis_z), 0, 0, 1e4, false },
	{ SEC_DIAGNOSIS, "false_alarms_per_h", KEY_DOUBLE, DG(false_alarms_per_h), 0, 1e-9, 1e4, false },
	{ SEC_DIAGNOSIS, "evidence_unit_s", KEY_DOUBLE, DG(evidence_unit_s), 0, 0.1, 86400, false },
	{ SEC_DIAGNOSIS, "spread_floor_db", KEY_DOUBLE, DG(spread_floor_db), 0, 0.01, 100, false },
	{ SEC_DIAGNOSIS, "model_spread_db", KEY_DOUBLE, DG(model_spread_db), 0, 0.01, 100, false },
	{ SEC_DIAGNOSIS, "bin_rpm", KEY_DOUBLE, DG(bin_rpm), 0, 1, 1e5, false },
	{ SEC_DIAGNOSIS, "learn_s", KEY_DOUBLE, DG(learn_s), 0, 1, 1e7, false },
	{ SEC_DIAGNOSIS, "flat_g", KEY_DOUBLE, DG(flat_g), 0, 0, 100, false },
	{ SEC_DIAGNOSIS, "clip_fraction", KEY_DOUBLE, DG(clip_fraction), 0, 0.1, 1, false },
	{ SEC_DIAGNOSIS, "no_tacho_s", KEY_DOUBLE, DG(no_tacho_s), 0, 1, 86400, false },
	{ SEC_SIGNATURES, "path", KEY_STRING, 0, STR(struct gw_config, signatures_path), 0, 0, false },
	{ SEC_CAPTURE, "enabled", KEY_BOOL, CP(enabled), 0, 0, 0, false },
	{ SEC_CAPTURE, "pre_s", KEY_DOUBLE, CP(pre_s), 0, 0, 600, false },
	{ SEC_CAPTURE, "post_s", KEY_DOUBLE, CP(post_s), 0, 0, 600, false },
	{ SEC_CAPTURE, "quota_mb", KEY_DOUBLE, CP(quota_mb), 0, 0.01, 1e7, false },
	{ SEC_WEB, "listen", KEY_STRING, WB(listen), STR(struct gw_web_cfg, listen), 0, 0, false },
	{ SEC_WEB, "assets", KEY_STRING, WB(assets), STR(struct gw_web_cfg, assets), 0, 0, false },
	{ SEC_WEB, "token_file", KEY_STRING, WB(token_file), STR(struct gw_web_cfg, token_file), 0, 0, false },
	{ SEC_WEB, "cert_file", KEY_STRING, WB(cert_file), STR(struct gw_web_cfg, cert_file), 0, 0, false },
	{ SEC_WEB, "key_file", KEY_STRING, WB(key_file), STR(struct gw_web_cfg, key_file), 0, 0, false },
	{ SEC_WEB, "max_clients", KEY_INT, WB(max_clients), 0, 1, 1024, false },
	{ SEC_WEB, "max_connections", KEY_INT, WB(max_connections), 0, 4, 10000, false },
	{ SEC_WEB, "max_per_ip", KEY_INT, WB(max_per_ip), 0, 1, 10000, false },
	{ SEC_WEB, "timeout_s", KEY_INT, WB(timeout_s), 0, 1, 3600, false },
	{ SEC_WEB, "curve_server_key", KEY_STRING, WB(curve_server_key), STR(struct gw_web_cfg, curve_server_key), 0, 0, false },
	{ SEC_WEB, "curve_client_key", KEY_STRING, WB(curve_client_key), STR(struct gw_web_cfg, curve_client_key), 0, 0, false },
	{ SEC_WEB, "allow_plaintext_remote", KEY_BOOL, WB(allow_plaintext_remote), 0, 0, 0, false },
	{ SEC_HISTORY, "enabled", KEY_BOOL, HI(enabled), 0, 0, 0, false },
	{ SEC_HISTORY, "path", KEY_STRING, HI(path), STR(struct gw_history_cfg, path), 0, 0, false },
	{ SEC_HISTORY, "raw_days", KEY_DOUBLE, HI(raw_days), 0, 0, 36500, false },
	{ SEC_HISTORY, "minute_days", KEY_DOUBLE, HI(minute_days), 0, 0, 36500, false },
	{ SEC_HISTORY, "hour_days", KEY_DOUBLE, HI(hour_days), 0, 0, 36500, false },
	{ SEC_HISTORY, "spectra_days", KEY_DOUBLE, HI(spectra_days), 0, 0, 36500, false },
	{ SEC_HISTORY, "spectra_count", KEY_INT, HI(spectra_count), 0, 0, 1000000000, false },
	{ SEC_HISTORY, "spectra_all_hours", KEY_DOUBLE, HI(spectra_all_hours), 0, 0, 876000, false },
	{ SEC_HISTORY, "spectra_every_min", KEY_DOUBLE, HI(spectra_every_min), 0, 0, 5256000, false },
	{ SEC_HISTORY, "max_mb", KEY_DOUBLE, HI(max_mb), 0, 0, 1e8, false },
	{ SEC_HISTORY, "batch_ms", KEY_INT, HI(batch_ms), 0, 10, 60000, false },
	{ SEC_MQTT, "host", KEY_STRING, MQ(host), STR(struct gw_mqtt_cfg, host), 0, 0, false },
	{ SEC_MQTT, "port", KEY_INT, MQ(port), 0, 1, 65535, false },
	{ SEC_MQTT, "site", KEY_STRING, MQ(site), STR(struct gw_mqtt_cfg, site), 0, 0, false },
	{ SEC_MQTT, "topic_prefix", KEY_STRING, MQ(topic_prefix), STR(struct gw_mqtt_cfg, topic_prefix), 0, 0, false },
	{ SEC_MQTT, "client_id", KEY_STRING, MQ(client_id), STR(struct gw_mqtt_cfg, client_id), 0, 0, false },
	{ SEC_MQTT, "username", KEY_STRING, MQ(username), STR(struct gw_mqtt_cfg, username), 0, 0, false },
	{ SEC_MQTT, "password_file", KEY_STRING, MQ(password_file), STR(struct gw_mqtt_cfg, password_file), 0, 0, false },
	{ SEC_MQTT, "ca_file", KEY_STRING, MQ(ca_file), STR(struct gw_mqtt_cfg, ca_file), 0, 0, false },
	{ SEC_MQTT, "cert_file", KEY_STRING, MQ(cert_file), STR(struct gw_mqtt_cfg, cert_file), 0, 0, false },
	{ SEC_MQTT, "key_file", KEY_STRING, MQ(key_file), STR(struct gw_mqtt_cfg, key_file), 0, 0, false },
	{ SEC_MQTT, "keepalive", KEY_INT, MQ(keepalive_s), 0, 5, 65535, false },
	{ SEC_MQTT, "protocol", KEY_ENUM, MQ(protocol), 0, 0, 0, false },
	{ SEC_MQTT, "qos_levels", KEY_INT, MQ(qos_levels), 0, 0, 1, false },
	{ SEC_MQTT, "qos_features", KEY_INT, MQ(qos_features), 0, 0, 1, false },
	{ SEC_POSTGRES, "conninfo", KEY_STRING, PG(conninfo), STR(struct gw_postgres_cfg, conninfo), 0, 0, false },
	{ SEC_POSTGRES, "batch_rows", KEY_INT, PG(batch_rows), 0, 1, 5000, false },
	{ SEC_BRIDGE, "state_directory", KEY_STRING, BR(state_directory), STR(struct gw_bridge_cfg, state_directory), 0, 0, false },
	{ SEC_BRIDGE, "spool_max_mb", KEY_DOUBLE, BR(spool_max_mb), 0, 1, 1e6, false },
	{ SEC_BRIDGE, "endpoints", KEY_STRING, BR(endpoints), STR(struct gw_bridge_cfg, endpoints), 0, 0, false },
	{ SEC_BRIDGE, "server_key_file", KEY_STRING, BR(server_key_file), STR(struct gw_bridge_cfg, server_key_file), 0, 0, false },
	{ SEC_BRIDGE, "client_key_file", KEY_STRING, BR(client_key_file), STR(struct gw_bridge_cfg, client_key_file), 0, 0, false },
	{ SEC_BRIDGE, "hwm", KEY_INT, BR(hwm), 0, 100, 10000000, false },
	{ SEC_BRIDGE, "status_interval_s", KEY_DOUBLE, BR(status_interval_s), 0, 0.2, 3600, false },
};
#define N_KEYS (sizeof keys / sizeof keys[0])

/* The words a KEY_ENUM accepts; the stored value is the word's index. */
static const struct {
	enum section_id section;
	const char *key;
	const char *const *names;
} enums[] = {
	{ SEC_SOURCE, "type", source_types },
	{ SEC_SOURCE, "format", gw_sample_format_names },
	{ SEC_SOURCE, "channel_map", channel_maps },
	{ SEC_CAN, "byte_order", gw_can_byte_order_names },
	{ SEC_CAN, "tacho_mode", gw_can_tacho_mode_names },
	{ SEC_ANALYSIS, "speed_fallback", gw_speed_fallback_names },
	{ SEC_MQTT, "protocol", mqtt_protocols },
	{ SEC_MODEL, "kind", gw_model_kind_names },
};

static const char *const *enum_names(const struct key_desc *k)
{
	static const char *const none[] = { NULL };

	for (size_t i = 0; i < sizeof enums / sizeof enums[0]; i++)
		if (enums[i].section == k->section && strcmp(enums[i].key, k->name) == 0)
			return enums[i].names;
	return none;
}

/* One instance of a section as met in the file. */
struct instance {
	enum section_id section;
	void *base;
	int line;
	int key_line[N_KEYS];   /* 0 = not seen */
};

#define MAX_INSTANCES (GW_MAX_SENSORS + GW_MAX_ALARMS + SEC_COUNT)

struct parser {
	struct gw_config *cfg;
	const char *name;
	char *err;
	int line;             /* line of the text inih is working on */
	int newlines;
	struct instance inst[MAX_INSTANCES];
	size_t n_inst;
	struct instance *cur; /* NULL before the first section */
	bool failed;
	/* string source */
	const char *text;
	size_t pos;
	FILE *file;
};

static void fail(struct parser *p, int line, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

static void fail(struct parser *p, int line, const char *fmt, ...)
{
	va_list ap;
	int n;

	if (p->failed)
		return;
	p->failed = true;
	n = line > 0 ? snprintf(p->err, GW_ERR_MAX, "%s:%d: ", p->name, line)
		     : snprintf(p->err, GW_ERR_MAX, "%s: ", p->name);
	if (n < 0 || n >= GW_ERR_MAX)
		return;
	va_start(ap, fmt);
	vsnprintf(p->err + n, GW_ERR_MAX - (size_t)n, fmt, ap);
	va_end(ap);
}

void gw_config_defaults(struct gw_config *cfg)
{
	memset(cfg, 0, sizeof *cfg);
	gw_gearbox_default(&cfg->gearbox);
	cfg->tacho = (struct gw_tacho_cfg){
		.channel = -1, .pulses_per_rev = 1, .shaft = GW_SHAFT_INPUT,
		.threshold_v = 2.5, .hysteresis_v = 0.5,
	};
	/* Sources of every value: etc/gearwatch.conf. */
	cfg->model = (struct gw_model_cfg){
		.kind = GW_MODEL_PLANAR,
		.sun_inertia_kgm2 = 3.2e-4, .planet_inertia_kgm2 = 1.6e-3,
		.ring_inertia_kgm2 = 0.097, .carrier_inertia_kgm2 = 0.02, .arm_inertia_kgm2 = 1.0,
		.planet_mass_kg = 1.2,
		.k_sp_min_n_per_m = 2.8e8, .k_sp_max_n_per_m = 5.6e8,
		.k_rp_min_n_per_m = 2.8e8, .k_rp_max_n_per_m = 5.6e8,
		.sun_shaft_nm_per_rad = 2.1e4, .carrier_hub_nm_per_rad = 6.8e6,
		.motor_coupling_nm_per_rad = 2.0e4,
		.ring_support_reaction_nm_per_rad = 5.0e7, .ring_support_test_nm_per_rad = 0,
		.rayleigh_alpha_per_s = 30, .rayleigh_beta_s = 3e-6,
		.load_nm = 600, .steps_per_mode_period = 18,
		.spall_length_mm = 20, .spall_width_mm = 3, .spall_depth_mm = 2,
		.crack_depth_mm = 5, .crack_angle_deg = 70,
		.young_modulus_pa = 2.06e11, .poisson_ratio = 0.3,
		.planet1_position_error_um = 1.0,
	};
	static const double table3_hz[] = { 352, 364, 386, 406, 413 };

	cfg->structure.mode_hz.n = sizeof table3_hz / sizeof table3_hz[0];
	memcpy(cfg->structure.mode_hz.v, table3_hz, sizeof table3_hz);
	cfg->structure.mode_damping = (struct gw_dlist){ .n = 1, .v = { 0.02 } };
	cfg->structure.mode_gain = (struct gw_dlist){ .n = 1, .v = { 4 } };
	cfg->structure.direct_gain = 1;
	cfg->structure.global_gain = 1;
	cfg->structure.planet_pass_gain = 1;
	cfg->structure.window_width_deg = 120;
	cfg->analysis = (struct gw_analysis_cfg){ /* analysis sections (issue 4) */
		.reference = GW_SHAFT_CARRIER, .block_carrier_revs = 48, .max_order = 0,
		.samples_per_rev = 0, .mesh_harmonics = 3, .sidebands = 3, .history_s = 4,
		.levels = { .interval_s = 1, .stopped_rpm = 60, .steady_band_pct = 2,
			    .state_dwell_s = 3, .ramp_rpm_per_s = 20 },
	};
	cfg->analysis.sweep_blocks = true;
	cfg->analysis.sweep_min_carrier_revs = 8;
	/* daemon defaults (issue 5): keep in step with etc/gearwatch.conf */
	/* field by field, never compound literals: the padding stays zero from the memset, so
	 * that the daemon can compare sections with memcmp on a reload */
	snprintf(cfg->daemon.machine, sizeof cfg->daemon.machine, "rig1");
	cfg->source.type = GW_SOURCE_REPLAY;
	cfg->source.realtime = true;
	cfg->source.rate = 51200;
	cfg->source.channels = 3;
	cfg->source.format = GW_FMT_S32_LE;
	cfg->source.period_frames = 1024;
	cfg->source.buffer_frames = 8192;
	cfg->source.block_frames = 1024;
	cfg->source.ring_blocks = 256;
	cfg->source.max_frames = 0;
	cfg->source.full_scale_v = 1.0;
	cfg->source.channel_map = GW_MAP_AUTO;
	snprintf(cfg->source.device, sizeof cfg->source.device, "default");
	snprintf(cfg->source.interface, sizeof cfg->source.interface, "can0");
	cfg->can.accel_id = 0x100;
	cfg->can.tacho_id = 0x101;
	cfg->can.accel_channels = 2;
	cfg->can.sample_bytes = 2;
	cfg->can.byte_order = GW_LITTLE_ENDIAN;
	cfg->can.lsb_v = 10.0 / 32768;
	cfg->can.tacho_mode = GW_CAN_TACHO_PULSE;
	cfg->can.tacho_high_v = 5.0;
	cfg->can.pulse_width_frames = 8;
	cfg->publish.wait_for_subscriber_s = 0;
	cfg->publish.hwm = 1000;
	cfg->publish.alarm_repeat_s = 10;
	cfg->publish.status_interval_s = 1;
	snprintf(cfg->publish.endpoint, sizeof cfg->publish.endpoint, "tcp://127.0.0.1:5790");
	snprintf(cfg->state_directory, sizeof cfg->state_directory, "/var/lib/gearwatch");
	/* diagnosis defaults (issue 6): keep in step with etc/gearwatch.conf */
	cfg->diagnosis = (struct gw_diagnosis_cfg){
		.min_rpm = 200, .max_rpm_per_s = 100, .alert_z = 6, .danger_z = 40,
		.danger_severity = 0.5, .hysteresis_z = 2, .false_alarms_per_h = 1e-4,
		.evidence_unit_s = 16,
		.spread_floor_db = 0.5, .model_spread_db = 3, .bin_rpm = 100, .learn_s = 600,
		.flat_g = 1e-4, .clip_fraction = 0.98, .no_tacho_s = 3,
	};
	cfg->capture = (struct gw_capture_cfg){
		.enabled = true, .pre_s = 10, .post_s = 5, .quota_mb = 200,
	};
	/* bridge defaults (issue 16): keep in step with etc/gearwatch.conf */
	cfg->mqtt.port = 1883;
	snprintf(cfg->mqtt.topic_prefix, sizeof cfg->mqtt.topic_prefix, "gearwatch");
	cfg->mqtt.keepalive_s = 30;
	cfg->mqtt.protocol = GW_MQTT_AUTO;
	cfg->mqtt.qos_levels = 1;
	cfg->mqtt.qos_features = 1;
	cfg->postgres.batch_rows = 500;
	snprintf(cfg->bridge.state_directory, sizeof cfg->bridge.state_directory,
		 "/var/lib/gearwatch-bridge");
	cfg->bridge.spool_max_mb = 256;
	cfg->bridge.hwm = 100000;
	cfg->bridge.status_interval_s = 10;
	snprintf(cfg->web.listen, sizeof cfg->web.listen, "127.0.0.1:8790");
	cfg->web.max_clients = 16;
	cfg->web.max_connections = 64;
	cfg->web.max_per_ip = 16;
	cfg->web.timeout_s = 15;
	/* history (issue 15): keep in step with etc/gearwatch.conf; field by field (memcmp) */
	cfg->history.enabled = true;
	snprintf(cfg->history.path, sizeof cfg->history.path, "history.sqlite");
	cfg->history.raw_days = 7;
	cfg->history.minute_days = 365;
	cfg->history.hour_days = 0;
	cfg->history.spectra_days = 30;
	cfg->history.spectra_count = 0;
	cfg->history.spectra_all_hours = 1;
	cfg->history.spectra_every_min = 10;
	cfg->history.max_mb = 4096;
	cfg->history.batch_ms = 1000;
}

void gw_config_history_path(const struct gw_config *cfg, char *out, size_t size)
{
	const char *p = cfg->history.path;

	if (!cfg->history.enabled || !p[0])
		snprintf(out, size, "%s", "");
	else if (p[0] == '/')
		snprintf(out, size, "%s", p);
	else
		snprintf(out, size, "%s/%s", cfg->state_directory, p);
}

const char *gw_source_type_name(enum gw_source_type t)
{
	return (unsigned)t < 4 ? source_types[t] : "?";
}

/* The NAME of a [name.NAME] instance. */
static const char *instance_name(const struct instance *in)
{
	if (in->section == SEC_SENSOR)
		return ((const struct gw_sensor_cfg *)in->base)->name;
	if (in->section == SEC_ALARM)
		return ((const struct gw_alarm_cfg *)in->base)->name;
	return "";
}

static const char *section_label(const struct instance *in, const struct gw_config *cfg)
{
	static char label[GW_NAME_MAX + 16];

	if (sections[in->section].named) {
		snprintf(label, sizeof label, "[%s.%s]", sections[in->section].name,
			 instance_name(in));
		return label;
	}
	(void)cfg;
	snprintf(label, sizeof label, "[%s]", sections[in->section].name);
	return label;
}

static bool valid_instance_name(const char *s)
{
	if (!*s || strlen(s) >= GW_NAME_MAX)
		return false;
	for (; *s; s++)
		if (!isalnum((unsigned char)*s) && *s != '_' && *s != '-')
			return false;
	return true;
}

/* Called by the line reader for every "[...]" line, so that empty sections are checked too. */
static void open_section(struct parser *p, const char *header)
{
	char name[256];
	const char *close = strchr(header, ']');
	size_t len;

	if (!close) {
		fail(p, p->line, "section header without ']'");
		return;
	}
	len = (size_t)(close - header - 1);
	if (len >= sizeof name) {
		fail(p, p->line, "section name too long");
		return;
	}
	memcpy(name, header + 1, len);
	name[len] = '\0';

	const char *dot = strchr(name, '.');
	size_t stem = dot ? (size_t)(dot - name) : len;
	int sec = -1;

	for (int i = 0; i < SEC_COUNT; i++)
		if (strlen(sections[i].name) == stem && strncmp(name, sections[i].name, stem) == 0)
			sec = i;
	if (sec < 0 || sections[sec].named != (dot != NULL)) {
		char valid[256] = "";
		size_t used = 0;

		for (int i = 0; i < SEC_COUNT && used < sizeof valid; i++)
			used += (size_t)snprintf(valid + used, sizeof valid - used, "%s[%s%s]",
						 i ? ", " : "", sections[i].name,
						 sections[i].named ? ".NAME" : "");
		fail(p, p->line, "unknown section [%s] (valid: %s)", name, valid);
		return;
	}
	for (size_t i = 0; i < p->n_inst; i++) {
		const struct instance *o = &p->inst[i];

		if (o->section != (enum section_id)sec)
			continue;
		if (!dot || strcmp(instance_name(o), dot + 1) == 0) {
			fail(p, p->line, "duplicate section [%s] (first at line %d)", name, o->line);
			return;
		}
	}
	if (p->n_inst >= MAX_INSTANCES ||
	    (sec == SEC_SENSOR && p->cfg->n_sensors >= GW_MAX_SENSORS) ||
	    (sec == SEC_ALARM && p->cfg->n_alarms >= GW_MAX_ALARMS)) {
		fail(p, p->line, "too many sections (at most %d sensors, %d alarms)", GW_MAX_SENSORS,
		     GW_MAX_ALARMS);
		return;
	}

	struct instance *in = &p->inst[p->n_inst++];

	memset(in, 0, sizeof *in);
	in->section = (enum section_id)sec;
	in->line = p->line;
	switch (sec) {
	case SEC_GEARBOX:
		in->base = &p->cfg->gearbox;
		break;
	case SEC_TACHO:
		in->base = &p->cfg->tacho;
		p->cfg->has_tacho = true;
		break;
	case SEC_ANALYSIS: /* analysis sections (issue 4) */
		in->base = &p->cfg->analysis;
		break;
	/* model and daemon sections (issues 3, 5): point in->base at their struct here */
	case SEC_MODEL:
		in->base = &p->cfg->model;
		break;
	case SEC_STRUCTURE:
		in->base = &p->cfg->structure;
		break;
	case SEC_DAEMON:
		in->base = &p->cfg->daemon;
		break;
	case SEC_SOURCE:
		in->base = &p->cfg->source;
		break;
	case SEC_CAN:
		in->base = &p->cfg->can;
		break;
	case SEC_PUBLISH:
		in->base = &p->cfg->publish;
		break;
	case SEC_BASELINE:
		in->base = p->cfg->baseline_path;
		break;
	case SEC_STATE:
		in->base = p->cfg->state_directory;
		break;
	case SEC_DIAGNOSIS:
		in->base = &p->cfg->diagnosis;
		break;
	case SEC_SIGNATURES:
		in->base = p->cfg->signatures_path;
		break;
	case SEC_CAPTURE:
		in->base = &p->cfg->capture;
		break;
	case SEC_WEB:
		in->base = &p->cfg->web;
		break;
	case SEC_HISTORY:
		in->base = &p->cfg->history;
		break;
	case SEC_MQTT:
		in->base = &p->cfg->mqtt;
		break;
	case SEC_POSTGRES:
		in->base = &p->cfg->postgres;
		break;
	case SEC_BRIDGE:
		in->base = &p->cfg->bridge;
		break;
	case SEC_ALARM: {
		struct gw_alarm_cfg *a = &p->cfg->alarm[p->cfg->n_alarms++];

		if (!valid_instance_name(dot + 1)) {
			fail(p, p->line, "alarm name '%s' must be 1-%d letters, digits, '_' or '-'",
			     dot + 1, GW_NAME_MAX - 1);
			return;
		}
		memset(a, 0, sizeof *a);
		snprintf(a->name, sizeof a->name, "%s", dot + 1);
		a->persist_blocks = 2;
		a->line = p->line;
		in->base = a;
		break;
	}
	case SEC_SENSOR: {
		struct gw_sensor_cfg *s = &p->cfg->sensor[p->cfg->n_sensors++];

		if (!valid_instance_name(dot + 1)) {
			fail(p, p->line, "sensor name '%s' must be 1-%d letters, digits, '_' or '-'",
			     dot + 1, GW_NAME_MAX - 1);
			return;
		}
		memset(s, 0, sizeof *s);
		snprintf(s->name, sizeof s->name, "%s", dot + 1);
		s->channel = -1;
		s->line = p->line;
		in->base = s;
		break;
	}
	}
	p->cur = in;
}

static int parse_value(struct parser *p, const struct key_desc *k, const char *value, void *dst)
{
	char *end;

	switch (k->type) {
	case KEY_INT: {
		errno = 0;
		long v = strtol(value, &end, 10);

		if (end == value || *end || errno) {
			fail(p, p->line, "%s: expected an integer, got '%s'", k->name, value);
			return -EINVAL;
		}
		if (v < k->min || v > k->max) {
			fail(p, p->line, "%s: %ld is out of range [%.0f, %.0f]", k->name, v, k->min,
			     k->max);
			return -ERANGE;
		}
		*(int *)dst = (int)v;
		return 0;
	}
	case KEY_DOUBLE: {
		errno = 0;
		double v = strtod(value, &end);

		if (end == value || *end || errno || !isfinite(v)) {
			fail(p, p->line, "%s: expected a number, got '%s'", k->name, value);
			return -EINVAL;
		}
		if (v < k->min || v > k->max) {
			fail(p, p->line, "%s: %g is out of range [%g, %g]", k->name, v, k->min, k->max);
			return -ERANGE;
		}
		*(double *)dst = v;
		return 0;
	}
	case KEY_MEMBER: {
		enum gw_member m;

		if (gw_member_parse(value, &m) < 0) {
			fail(p, p->line, "%s: expected sun, ring or carrier, got '%s'", k->name, value);
			return -EINVAL;
		}
		*(enum gw_member *)dst = m;
		return 0;
	}
	case KEY_SHAFT:
		if (strcmp(value, "input") == 0) {
			*(enum gw_shaft *)dst = GW_SHAFT_INPUT;
		} else if (strcmp(value, "carrier") == 0) {
			*(enum gw_shaft *)dst = GW_SHAFT_CARRIER;
		} else {
			fail(p, p->line, "%s: expected input or carrier, got '%s'", k->name, value);
			return -EINVAL;
		}
		return 0;
	case KEY_DLIST: {
		struct gw_dlist *l = dst;
		const char *s = value;

		l->n = 0;
		for (;;) {
			s += strspn(s, " \t,");
			if (!*s)
				break;
			if (l->n >= GW_DLIST_MAX) {
				fail(p, p->line, "%s: at most %d values", k->name, GW_DLIST_MAX);
				return -EINVAL;
			}
			errno = 0;
			double v = strtod(s, &end);

			if (end == s || errno || !isfinite(v) || (*end && !strchr(" \t,", *end))) {
				fail(p, p->line, "%s: expected numbers separated by blanks or commas, "
						 "got '%s'", k->name, value);
				return -EINVAL;
			}
			if (v < k->min || v > k->max) {
				fail(p, p->line, "%s: %g is out of range [%g, %g]", k->name, v, k->min,
				     k->max);
				return -ERANGE;
			}
			l->v[l->n++] = v;
			s = end;
		}
		if (l->n == 0) {
			fail(p, p->line, "%s: expected at least one number", k->name);
			return -EINVAL;
		}
		return 0;
	}
	case KEY_BOOL:
		if (!strcmp(value, "true") || !strcmp(value, "yes") || !strcmp(value, "1")) {
			*(bool *)dst = true;
		} else if (!strcmp(value, "false") || !strcmp(value, "no") || !strcmp(value, "0")) {
			*(bool *)dst = false;
		} else {
			fail(p, p->line, "%s: expected true or false, got '%s'", k->name, value);
			return -EINVAL;
		}
		return 0;
	case KEY_ENUM: {
		const char *const *names = enum_names(k);
		char valid[128] = "";
		size_t used = 0;

		for (int i = 0; names[i]; i++) {
			if (strcmp(value, names[i]) == 0) {
				*(int *)dst = i;
				return 0;
			}
			used += (size_t)snprintf(valid + used, sizeof valid - used, "%s%s",
						 i ? ", " : "", names[i]);
			if (used >= sizeof valid)
				break;
		}
		fail(p, p->line, "%s: expected one of %s, got '%s'", k->name, valid, value);
		return -EINVAL;
	}
	case KEY_CANID: {
		if (strcmp(value, "none") == 0) {
			*(int *)dst = -1;
			return 0;
		}
		errno = 0;
		unsigned long v = strtoul(value, &end, 0);

		if (end == value || *end || errno || value[0] == '-' || v > 0x1FFFFFFFul) {
			fail(p, p->line, "%s: expected a CAN id 0-0x7FF (standard) or up to "
					 "0x1FFFFFFF (extended), or none, got '%s'", k->name, value);
			return -EINVAL;
		}
		*(int *)dst = (int)v;
		return 0;
	}
	case KEY_STRING:
		if (strlen(value) >= k->size) {
			fail(p, p->line, "%s: longer than %zu characters", k->name, k->size - 1);
			return -EINVAL;
		}
		memcpy(dst, value, strlen(value) + 1);
		return 0;
	}
	return -EINVAL;
}

/* Keys an older gearwatch knew: a configuration that still has one is told what took its
 * place, instead of a list of the valid keys. */
static const struct {
	enum section_id section;
	const char *name, *by;
} replaced[] = {
	{ SEC_DIAGNOSIS, "persist_k", "the k-of-n persistence was replaced by evidence over time; "
	  "set false_alarms_per_h (and evidence_unit_s) instead, gearwatch.conf(5)" },
	{ SEC_DIAGNOSIS, "persist_n", "the k-of-n persistence was replaced by evidence over time; "
	  "set false_alarms_per_h (and evidence_unit_s) instead, gearwatch.conf(5)" },
};

static int on_key(void *user, const char *section, const char *name, const char *value)
{
	struct parser *p = user;
	struct instance *in = p->cur;

	(void)section;
	if (p->failed)
		return 0;
	if (!in) {
		fail(p, p->line, "key '%s' outside any section", name);
		return 0;
	}
	for (size_t i = 0; i < N_KEYS; i++) {
		const struct key_desc *k = &keys[i];

		if (k->section != in->section || strcmp(k->name, name) != 0)
			continue;
		if (in->key_line[i]) {
			fail(p, p->line, "duplicate key '%s' in %s (first at line %d)", name,
			     section_label(in, p->cfg), in->key_line[i]);
			return 0;
		}
		in->key_line[i] = p->line;
		return parse_value(p, k, value, (char *)in->base + k->offset) == 0;
	}

	for (size_t i = 0; i < sizeof replaced / sizeof replaced[0]; i++)
		if (replaced[i].section == in->section && strcmp(replaced[i].name, name) == 0) {
			fail(p, p->line, "'%s' in %s is no longer a key: %s", name,
			     section_label(in, p->cfg), replaced[i].by);
			return 0;
		}

	char valid[512] = "";
	size_t used = 0;

	for (size_t i = 0; i < N_KEYS && used < sizeof valid; i++)
		if (keys[i].section == in->section)
			used += (size_t)snprintf(valid + used, sizeof valid - used, "%s%s",
						 used ? ", " : "", keys[i].name);
	fail(p, p->line, "unknown key '%s' in %s (valid: %s)", name, section_label(in, p->cfg),
	     valid);
	return 0;
}

/* inih asks for one line at a time: counting them here gives every message its line, and
 * section headers are checked here so that an empty unknown section is still reported.
 * Leading blanks are dropped, so indentation never turns into inih's value continuation. */
static int next_char(struct parser *p)
{
	if (p->file)
		return getc(p->file);
	return p->text[p->pos] ? (unsigned char)p->text[p->pos++] : EOF;
}

static char *read_line(char *buf, int size, void *stream)
{
	struct parser *p = stream;
	size_t n = 0;
	int c = EOF;
	bool nul = false;

	/* by character, not fgets: a NUL byte must not hide the rest of its line */
	while (n + 1 < (size_t)size && (c = next_char(p)) != EOF) {
		if (c == '\0') {
			nul = true;
			continue;
		}
		buf[n++] = (char)c;
		if (c == '\n')
			break;
	}
	if (n == 0 && c == EOF && !nul)
		return NULL;
	buf[n] = '\0';
	p->line = p->newlines + 1;
	size_t len = n;

	if (nul)
		fail(p, p->line, "NUL byte in the line (a text file was expected)");
	if (len && buf[len - 1] == '\n')
		p->newlines++;
	else if (len + 1 == (size_t)size)
		fail(p, p->line, "line longer than %d characters", size - 2);

	size_t lead = strspn(buf, " \t\r");

	if (lead)
		memmove(buf, buf + lead, len - lead + 1);
	if (buf[0] == '[' && !p->failed)
		open_section(p, buf);
	return buf;
}

static int key_line(const struct instance *in, const char *name)
{
	for (size_t i = 0; i < N_KEYS; i++)
		if (keys[i].section == in->section && strcmp(keys[i].name, name) == 0)
			return in->key_line[i] ? in->key_line[i] : in->line;
	return in->line;
}

/* The first instance of a section, or NULL when the file has none. */
static const struct instance *first_instance(const struct parser *p, enum section_id section)
{
	for (size_t i = 0; i < p->n_inst; i++)
		if (p->inst[i].section == section)
			return &p->inst[i];
	return NULL;
}

/* A module's verdict on its section (struct gw_check), at the line where the last of the keys
 * it names was set: the section's line when none was, 0 when the file has no such section
 * (the defaults themselves are at fault). */
static void fail_check(struct parser *p, enum section_id section, const struct gw_check *c)
{
	const struct instance *in = first_instance(p, section);
	int line = in ? in->line : 0;

	for (size_t k = 0; in && c->key[k]; k++) {
		const int at = key_line(in, c->key[k]);

		if (at > line)
			line = at;
	}
	fail(p, line, "[%s]: %s", sections[section].name, c->what);
}

/* [model] and [structure] relations between keys (issue 3). */
static void validate_model(struct parser *p, const struct instance *in)
{
	const struct gw_model_cfg *m = &p->cfg->model;
	const struct gw_structure_cfg *st = &p->cfg->structure;

	if (in->section == SEC_MODEL) {
		if (m->k_sp_max_n_per_m < m->k_sp_min_n_per_m)
			fail(p, key_line(in, "k_sp_max_n_per_m"),
			     "[model]: k_sp_max_n_per_m must be >= k_sp_min_n_per_m");
		if (m->k_rp_max_n_per_m < m->k_rp_min_n_per_m)
			fail(p, key_line(in, "k_rp_max_n_per_m"),
			     "[model]: k_rp_max_n_per_m must be >= k_rp_min_n_per_m");
	}
	if (in->section == SEC_STRUCTURE) {
		if (st->mode_damping.n != 1 && st->mode_damping.n != st->mode_hz.n)
			fail(p, key_line(in, "mode_damping"),
			     "[structure]: mode_damping has %zu values; expected 1 or one per mode_hz (%zu)",
			     st->mode_damping.n, st->mode_hz.n);
		if (st->mode_gain.n != 1 && st->mode_gain.n != st->mode_hz.n)
			fail(p, key_line(in, "mode_gain"),
			     "[structure]: mode_gain has %zu values; expected 1 or one per mode_hz (%zu)",
			     st->mode_gain.n, st->mode_hz.n);
	}
}

/* The instance whose struct is base (a [sensor.NAME] or [alarm.NAME]), or NULL. */
static const struct instance *instance_of(const struct parser *p, const void *base)
{
	for (size_t i = 0; i < p->n_inst; i++)
		if (p->inst[i].base == base)
			return &p->inst[i];
	return NULL;
}

/* The later of two keys' lines (a relation between them broke where the second was set). */
static int later_line(const struct instance *a, const char *ka, const struct instance *b,
		      const char *kb)
{
	const int la = a ? key_line(a, ka) : 0, lb = b ? key_line(b, kb) : 0;

	return la > lb ? la : lb;
}

/* Relations between the keys of the sections whose modules sit above common/ (the daemon's):
 * the configuration checks them itself, at the line of the keys concerned. */
static void validate_daemon(struct parser *p)
{
	struct gw_config *cfg = p->cfg;
	const struct gw_publish_cfg *pub = &cfg->publish;
	const struct instance *publish = first_instance(p, SEC_PUBLISH);

	if (cfg->source.start_time[0] &&
	    gw_parse_wall_time(cfg->source.start_time, &cfg->source.start_ms) < 0) {
		const struct instance *in = first_instance(p, SEC_SOURCE);

		fail(p, in ? key_line(in, "start_time") : 0, "[source] start_time: expected an ISO "
		     "8601 time such as 2026-12-14T08:00:00Z (no zone: local time), got '%s'",
		     cfg->source.start_time);
		return;
	}

	if (!valid_instance_name(cfg->daemon.machine)) {
		const struct instance *in = first_instance(p, SEC_DAEMON);

		fail(p, in ? key_line(in, "machine") : 0, "[daemon] machine: '%s' must be 1-%d "
		     "letters, digits, '_' or '-'", cfg->daemon.machine, GW_NAME_MAX - 1);
		return;
	}
	for (size_t i = 0; i < cfg->n_alarms; i++) {
		const struct gw_alarm_cfg *a = &cfg->alarm[i];
		const struct instance *in = instance_of(p, a);

		if (a->danger < a->alert) {
			fail(p, later_line(in, "alert", in, "danger"), "[alarm.%s]: danger (%g) must "
			     "not be below alert (%g)", a->name, a->danger, a->alert);
			return;
		}
	}
	if (!pub->curve_secret_key_file[0] != !pub->curve_allowed_clients[0]) {
		/* CURVE without the ZAP list would let any key in: both or neither */
		fail(p, publish ? key_line(publish, pub->curve_secret_key_file[0] ?
					   "curve_secret_key_file" : "curve_allowed_clients") : 0,
		     "[publish]: curve_secret_key_file and curve_allowed_clients go together "
		     "(encryption without the list of allowed clients would let any client in)");
		return;
	}
	if (!pub->curve_secret_key_file[0] && !pub->allow_plaintext_remote &&
	    !gw_endpoint_is_local(pub->endpoint)) {
		fail(p, publish ? key_line(publish, "endpoint") : 0,
		     "[publish] endpoint: '%s' is reachable from the network: set "
		     "curve_secret_key_file and curve_allowed_clients (encrypted, authenticated), "
		     "or allow_plaintext_remote = yes to publish in plaintext", pub->endpoint);
	}
}

/* [web]: the listen address parses, TLS is whole, and a page reachable from the network is
 * encrypted unless plaintext is asked for (as [publish] endpoint). */
static void validate_web(struct parser *p)
{
	const struct gw_web_cfg *w = &p->cfg->web;
	const struct instance *in = first_instance(p, SEC_WEB);
	struct gw_webreq_err e = { 0 };
	char host[256];
	unsigned port;
	bool v6;

	if (gw_webreq_listen_parse(w->listen, host, sizeof host, &port, &v6, &e) < 0) {
		fail(p, in ? key_line(in, "listen") : 0, "[web] listen: %s", e.msg);
		return;
	}
	if (!w->cert_file[0] != !w->key_file[0]) {
		fail(p, in ? key_line(in, w->cert_file[0] ? "cert_file" : "key_file") : 0,
		     "[web]: cert_file and key_file go together (HTTPS needs the certificate and "
		     "its private key)");
		return;
	}
	if (!w->curve_server_key[0] != !w->curve_client_key[0]) {
		fail(p, in ? key_line(in, w->curve_server_key[0] ? "curve_server_key" :
				      "curve_client_key") : 0,
		     "[web]: curve_server_key and curve_client_key go together (the daemon's "
		     "public key and this server's key pair)");
		return;
	}
	if (!gw_webreq_host_is_loopback(host) && !w->cert_file[0] && !w->allow_plaintext_remote)
		fail(p, in ? key_line(in, "listen") : 0,
		     "[web] listen: '%s' is reachable from the network: set cert_file and "
		     "key_file (HTTPS), or allow_plaintext_remote = yes to serve plain HTTP",
		     w->listen);
}

/* A channel feeds one consumer only. */
static void validate_channels(struct parser *p)
{
	const struct gw_config *cfg = p->cfg;
	const struct instance *tacho = first_instance(p, SEC_TACHO);

	for (size_t i = 0; i < cfg->n_sensors && !p->failed; i++) {
		const struct gw_sensor_cfg *s = &cfg->sensor[i];
		const struct instance *in = instance_of(p, s);

		for (size_t j = 0; j < i && !p->failed; j++)
			if (cfg->sensor[j].channel == s->channel)
				fail(p, later_line(instance_of(p, &cfg->sensor[j]), "channel", in,
						   "channel"),
				     "[sensor.%s]: channel %d is already used by [sensor.%s]", s->name,
				     s->channel, cfg->sensor[j].name);
		if (!p->failed && cfg->has_tacho && cfg->tacho.channel == s->channel)
			fail(p, later_line(in, "channel", tacho, "channel"),
			     "[sensor.%s]: channel %d is the tacho's", s->name, s->channel);
	}
}

static void validate(struct parser *p)
{
	struct gw_config *cfg = p->cfg;
	struct gw_check c;

	for (size_t i = 0; i < p->n_inst && !p->failed; i++) {
		const struct instance *in = &p->inst[i];

		validate_model(p, in);
		for (size_t k = 0; k < N_KEYS; k++)
			if (keys[k].section == in->section && keys[k].required && !in->key_line[k])
				fail(p, in->line, "%s: missing required key '%s'",
				     section_label(in, cfg), keys[k].name);
	}
	if (p->failed)
		return;
	/* each module checks the section it owns; the verdict names the keys at fault */
	if (gw_gearbox_validate(&cfg->gearbox, &c) < 0) {
		fail_check(p, SEC_GEARBOX, &c);
		return;
	}
	validate_daemon(p);
	if (p->failed)
		return;
	validate_web(p);
	if (p->failed)
		return;
	if (gw_diagnosis_cfg_check(&cfg->diagnosis, &c) < 0) {
		fail_check(p, SEC_DIAGNOSIS, &c);
		return;
	}
	if (gw_can_cfg_check(&cfg->can, &c) < 0) {
		fail_check(p, SEC_CAN, &c);
		return;
	}
	if (gw_analysis_cfg_check(&cfg->analysis, &c) < 0) {
		fail_check(p, SEC_ANALYSIS, &c);
		return;
	}
	validate_channels(p);
}

static int run(struct parser *p)
{
	int r = ini_parse_stream(read_line, p, on_key, p);

	if (!p->failed && r > 0)
		fail(p, r, "syntax error (expected [section], key = value or a comment)");
	else if (!p->failed && r < 0)
		fail(p, 0, "cannot parse (out of memory)");
	if (!p->failed)
		validate(p);
	return p->failed ? -EINVAL : 0;
}

int gw_config_load_string(const char *text, const char *name, struct gw_config *cfg,
			  char err[GW_ERR_MAX])
{
	struct parser p = { .cfg = cfg, .name = name, .err = err, .text = text };

	err[0] = '\0';
	gw_config_defaults(cfg);
	snprintf(cfg->path, sizeof cfg->path, "%s", name);
	return run(&p);
}

int gw_config_load(const char *path, struct gw_config *cfg, char err[GW_ERR_MAX])
{
	struct parser p = { .cfg = cfg, .name = path, .err = err };
	int r;

	err[0] = '\0';
	gw_config_defaults(cfg);
	snprintf(cfg->path, sizeof cfg->path, "%s", path);
	r = gw_file_readable(path);
	p.file = r < 0 ? NULL : fopen(path, "re");
	if (!p.file) {
		r = r < 0 ? r : -errno;
		gw_errf(err, "%s: cannot open: %s", path, gw_file_error(r));
		return r;
	}
	r = run(&p);
	if (!r && ferror(p.file)) {
		snprintf(err, GW_ERR_MAX, "%s: read error", path);
		r = -EIO;
	}
	fclose(p.file);
	return r;
}

void gw_config_get_map(const struct gw_config *cfg, struct gw_chanmap *map)
{
	memcpy(map->sensor, cfg->sensor, sizeof map->sensor);
	map->n_sensors = cfg->n_sensors;
	map->tacho = cfg->tacho;
	map->has_tacho = cfg->has_tacho;
}

void gw_config_set_map(struct gw_config *cfg, const struct gw_chanmap *map)
{
	memcpy(cfg->sensor, map->sensor, sizeof cfg->sensor);
	cfg->n_sensors = map->n_sensors;
	cfg->tacho = map->tacho;
	cfg->has_tacho = map->has_tacho;
}

int gw_config_map_recording(struct gw_config *cfg, struct gw_recording *rec,
			    enum gw_channel_map mode, char err[GW_ERR_MAX])
{
	struct gw_chanmap map;
	int r;

	gw_config_get_map(cfg, &map);
	r = gw_recording_map(rec, mode, &map, err);
	if (r == 0)
		gw_config_set_map(cfg, &map);
	return r;
}

int gw_config_check_recording(const struct gw_config *cfg, const struct gw_recording *rec,
			      char err[GW_ERR_MAX])
{
	struct gw_chanmap map;

	gw_config_get_map(cfg, &map);
	return gw_recording_check_map(rec, &map, cfg->path, err);
}

void gw_config_sidecar(const struct gw_config *cfg, double rate, struct gw_sidecar *s)
{
	const struct gw_rig rig = gw_config_rig(cfg);

	gw_sidecar_from_rig(&rig, rate, s);
}

double gw_config_full_scale_v(const struct gw_config *cfg, bool integer_recording)
{
	const struct gw_source_cfg *s = &cfg->source;
	const bool live = s->type == GW_SOURCE_ALSA || s->type == GW_SOURCE_CAN ||
			  s->type == GW_SOURCE_CANDUMP;

	if ((live && s->format != GW_FMT_FLOAT_LE) ||
	    (s->type == GW_SOURCE_REPLAY && integer_recording))
		return s->full_scale_v;
	return INFINITY;
}

void gw_config_signatures_path(const struct gw_config *cfg, char *out, size_t size)
{
	const char *slash = strrchr(cfg->path, '/');

	if (cfg->signatures_path[0]) {
		snprintf(out, size, "%s", cfg->signatures_path);
		return;
	}
	if (slash)
		snprintf(out, size, "%.*s/signatures.json", (int)(slash - cfg->path), cfg->path);
	else
		snprintf(out, size, "signatures.json");
	if (access(out, R_OK) != 0)
		out[0] = '\0';
}

const struct gw_sensor_cfg *gw_config_sensor_by_channel(const struct gw_config *cfg, int channel)
{
	for (size_t i = 0; i < cfg->n_sensors; i++)
		if (cfg->sensor[i].channel == channel)
			return &cfg->sensor[i];
	return NULL;
}
