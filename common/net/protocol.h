/* The protocol between gearwatchd and its clients, in one place for both sides (as chrony's
 * candm.h serves chronyd and chronyc): the published topics and their schema version, the
 * alarm levels, and the control socket's commands and replies. gearwatch-messages(7) is the
 * user's description of every field.
 *
 * Publishing: a ZeroMQ XPUB socket sends multipart messages [topic, JSON]. The topic is
 * "<kind>.<machine>", kind one of the gw_topic kinds below, machine the [daemon] machine
 * name (letters, digits, '_', '-'), e.g. "alarm.rig1"; a client subscribes by prefix ("alarm."
 * takes every machine's alarms). Every message carries the header "schema"
 * (GW_SCHEMA_VERSION), "topic", "machine", "seq" (per topic from 0, +1 a message: a gap is a
 * loss), "wall_time" and "wall_time_ms"; the event log's records carry "schema" too.
 *
 * Levels: every state a message names ("state", "previous", "alarm_state", "level", ...) is
 * one of "ok", "alert", "danger", ordered so: a higher level is worse.
 *
 * Control: a local stream socket GW_CONTROL_SOCKET in the daemon's state directory. The
 * client sends one line "COMMAND [ARGUMENT]\n" of at most GW_CONTROL_LINE_MAX bytes within
 * GW_CONTROL_CLIENT_TIMEOUT_MS, and reads one line of JSON until the daemon closes:
 *   {"ok": true, ...}  or  {"ok": false, "error": "what went wrong"}
 *   ack                 acknowledge the diagnosis' alarm: {"state", "acknowledged",
 *                       "logged" (the record is on disk), "log_error" when it is not}
 *   status              the condition monitor's state, diagnosis, baseline, captures
 *   learn-baseline [S]  learn a healthy baseline from the next S seconds of stream */
#ifndef GW_NET_PROTOCOL_H
#define GW_NET_PROTOCOL_H

#include <stdbool.h>
#include <stddef.h>

#define GW_SCHEMA_VERSION 1

/* New kinds go before GW_TOPIC_COUNT: the values index per-topic counters. */
enum gw_topic { GW_TOPIC_ALARM, GW_TOPIC_FEATURES, GW_TOPIC_STATUS, GW_TOPIC_LEVELS,
		GW_TOPIC_COUNT };

/* "alarm", "features", "status", "levels"; "?" for anything else. */
const char *gw_topic_kind(enum gw_topic t);

/* Split a topic of len bytes (not NUL-terminated: a ZeroMQ frame) into its kind and machine:
 * 0, or -EINVAL when it is not "<kind>.<machine>" with a known kind and a non-empty machine.
 * machine may be NULL. */
int gw_topic_parse(const char *topic, size_t len, enum gw_topic *kind, const char **machine,
		   size_t *machine_len);

/* A machine name: 1 to GW_MACHINE_NAME_MAX letters, digits, '_' or '-'. */
#define GW_MACHINE_NAME_MAX 31
bool gw_machine_name_ok(const char *name, size_t len);

/* Whether a subscription (a topic prefix, len bytes, not NUL-terminated) asks for something
 * the daemon publishes: the empty one (everything), a prefix of "<kind>." for a kind, or
 * "<kind>." followed by 1 to GW_MACHINE_NAME_MAX characters of a machine name. Anything
 * else (a stranger's bytes) is refused without touching the publisher's matching. */
bool gw_topic_prefix_ok(const void *data, size_t len);
/* The longest subscription gw_topic_prefix_ok accepts ("features" is the longest kind). */
#define GW_TOPIC_PREFIX_MAX (sizeof "features." - 1 + GW_MACHINE_NAME_MAX)

enum gw_level { GW_LEVEL_OK, GW_LEVEL_ALERT, GW_LEVEL_DANGER, GW_LEVEL_COUNT };

/* "ok", "alert", "danger"; "?" for anything else. */
const char *gw_level_name(enum gw_level l);

/* The level named s; -EINVAL (and *out untouched) for NULL or any other word. */
int gw_level_parse(const char *s, enum gw_level *out);

#define GW_CONTROL_SOCKET "control.sock"
#define GW_CONTROL_LINE_MAX 256
#define GW_CONTROL_CLIENT_TIMEOUT_MS 200

enum gw_ctl_cmd { GW_CTL_ACK, GW_CTL_STATUS, GW_CTL_LEARN_BASELINE, GW_CTL_COUNT };

/* "ack", "status", "learn-baseline". */
const char *gw_ctl_cmd_name(enum gw_ctl_cmd c);

/* "ack, status or learn-baseline [SECONDS]": what a refusal tells the user to send. */
const char *gw_ctl_usage(void);

/* The command named name; -EINVAL for any other. */
int gw_ctl_cmd_parse(const char *name, enum gw_ctl_cmd *out);

/* Whether cmd takes an argument (learn-baseline's SECONDS, optional). */
bool gw_ctl_cmd_takes_arg(enum gw_ctl_cmd c);

/* One request line as the control socket received it (len bytes, without the newline; a
 * trailing CR is ignored): 0 with *cmd and arg ("" when none; at most GW_CONTROL_LINE_MAX
 * bytes), or -EINVAL with why = what is wrong ("unknown command 'x'", "ack: too many
 * arguments", "empty command", "a NUL byte in the request"), for the reply. */
int gw_ctl_parse_line(const char *line, size_t len, enum gw_ctl_cmd *cmd,
		      char arg[GW_CONTROL_LINE_MAX + 1], char why[GW_CONTROL_LINE_MAX + 64]);

/* Whether a ZeroMQ endpoint stays on this host: ipc://, inproc://, or tcp:// / ws:// on
 * 127.0.0.0/8, [::1], localhost or the interface lo. Anything else (a wildcard, an address
 * or interface of the network, pgm, udp...) is remote. */
bool gw_endpoint_is_local(const char *endpoint);

/* STATE_DIR/GW_CONTROL_SOCKET into out; -ENAMETOOLONG when it does not fit out or a
 * sockaddr_un's sun_path. */
int gw_control_path_for(const char *state_dir, char *out, size_t size);

#endif
