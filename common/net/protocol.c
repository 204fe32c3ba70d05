#include "protocol.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/un.h>

static const char *const topic_kinds[GW_TOPIC_COUNT] = { "alarm", "features", "status",
							  "levels" };
static const char *const level_names[GW_LEVEL_COUNT] = { "ok", "alert", "danger" };
static const char *const ctl_names[GW_CTL_COUNT] = { "ack", "status", "learn-baseline" };

const char *gw_topic_kind(enum gw_topic t)
{
	return (unsigned)t < GW_TOPIC_COUNT ? topic_kinds[t] : "?";
}

int gw_topic_parse(const char *topic, size_t len, enum gw_topic *kind, const char **machine,
		   size_t *machine_len)
{
	const char *dot = memchr(topic, '.', len);

	if (!dot || dot + 1 == topic + len)
		return -EINVAL;
	for (int t = 0; t < GW_TOPIC_COUNT; t++) {
		const size_t n = strlen(topic_kinds[t]);

		if ((size_t)(dot - topic) != n || memcmp(topic, topic_kinds[t], n) != 0)
			continue;
		*kind = (enum gw_topic)t;
		if (machine)
			*machine = dot + 1;
		if (machine_len)
			*machine_len = len - n - 1;
		return 0;
	}
	return -EINVAL;
}

/* ASCII whatever the locale: what a stranger sends is compared byte by byte */
static bool machine_char(unsigned char c)
{
	return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
	       c == '_' || c == '-';
}

bool gw_machine_name_ok(const char *name, size_t len)
{
	if (len < 1 || len > GW_MACHINE_NAME_MAX)
		return false;
	for (size_t i = 0; i < len; i++)
		if (!machine_char((unsigned char)name[i]))
			return false;
	return true;
}

bool gw_topic_prefix_ok(const void *data, size_t len)
{
	const char *s = data;

	if (len == 0)
		return true;
	for (int t = 0; t < GW_TOPIC_COUNT; t++) {
		const size_t n = strlen(topic_kinds[t]);

		/* a prefix of "<kind>." */
		if (len <= n + 1 && memcmp(s, topic_kinds[t], len < n ? len : n) == 0 &&
		    (len <= n || s[n] == '.'))
			return true;
		/* "<kind>." and a machine name, or its beginning */
		if (len > n + 1 && memcmp(s, topic_kinds[t], n) == 0 && s[n] == '.')
			return gw_machine_name_ok(s + n + 1, len - n - 1);
	}
	return false;
}

const char *gw_level_name(enum gw_level l)
{
	return (unsigned)l < GW_LEVEL_COUNT ? level_names[l] : "?";
}

int gw_level_parse(const char *s, enum gw_level *out)
{
	for (int l = 0; s && l < GW_LEVEL_COUNT; l++)
		if (strcmp(s, level_names[l]) == 0) {
			*out = (enum gw_level)l;
			return 0;
		}
	return -EINVAL;
}

const char *gw_ctl_cmd_name(enum gw_ctl_cmd c)
{
	return (unsigned)c < GW_CTL_COUNT ? ctl_names[c] : "?";
}

const char *gw_ctl_usage(void)
{
	return "ack, status or learn-baseline [SECONDS]";
}

int gw_ctl_cmd_parse(const char *name, enum gw_ctl_cmd *out)
{
	for (int c = 0; c < GW_CTL_COUNT; c++)
		if (strcmp(name, ctl_names[c]) == 0) {
			*out = (enum gw_ctl_cmd)c;
			return 0;
		}
	return -EINVAL;
}

bool gw_ctl_cmd_takes_arg(enum gw_ctl_cmd c)
{
	return c == GW_CTL_LEARN_BASELINE;
}

int gw_ctl_parse_line(const char *line, size_t len, enum gw_ctl_cmd *cmd,
		      char arg[GW_CONTROL_LINE_MAX + 1], char why[GW_CONTROL_LINE_MAX + 64])
{
	char buf[GW_CONTROL_LINE_MAX + 1];
	char *word, *extra, *save = NULL;

	arg[0] = '\0';
	if (len > GW_CONTROL_LINE_MAX) {
		snprintf(why, GW_CONTROL_LINE_MAX + 64, "request longer than %d bytes (expected %s)",
			 GW_CONTROL_LINE_MAX, gw_ctl_usage());
		return -EINVAL;
	}
	if (memchr(line, '\0', len)) {
		snprintf(why, GW_CONTROL_LINE_MAX + 64, "a NUL byte in the request (expected %s)",
			 gw_ctl_usage());
		return -EINVAL;
	}
	memcpy(buf, line, len);
	buf[len] = '\0';
	if (len && buf[len - 1] == '\r')
		buf[len - 1] = '\0';
	word = strtok_r(buf, " \t", &save);
	if (!word) {
		snprintf(why, GW_CONTROL_LINE_MAX + 64, "empty command (expected %s)", gw_ctl_usage());
		return -EINVAL;
	}
	if (gw_ctl_cmd_parse(word, cmd) < 0) {
		/* quoted back in a JSON reply: printable ASCII only (jansson refuses bad UTF-8) */
		for (char *c = word; *c; c++)
			if (*c < 0x20 || *c > 0x7e)
				*c = '?';
		snprintf(why, GW_CONTROL_LINE_MAX + 64, "unknown command '%.64s' (expected %s)", word,
			 gw_ctl_usage());
		return -EINVAL;
	}
	extra = strtok_r(NULL, " \t", &save);
	if (extra && (!gw_ctl_cmd_takes_arg(*cmd) || strtok_r(NULL, " \t", &save))) {
		snprintf(why, GW_CONTROL_LINE_MAX + 64, "%s: too many arguments (expected %s)", word,
			 gw_ctl_usage());
		return -EINVAL;
	}
	if (extra)
		snprintf(arg, GW_CONTROL_LINE_MAX + 1, "%s", extra);
	return 0;
}

int gw_control_path_for(const char *state_dir, char *out, size_t size)
{
	const size_t max = sizeof(((struct sockaddr_un *)0)->sun_path);
	const int n = snprintf(out, size, "%s/%s", state_dir, GW_CONTROL_SOCKET);

	return n < 0 || (size_t)n >= size || (size_t)n >= max ? -ENAMETOOLONG : 0;
}

bool gw_endpoint_is_local(const char *endpoint)
{
	const char *host, *colon;
	size_t n;

	if (!strncmp(endpoint, "ipc://", 6) || !strncmp(endpoint, "inproc://", 9))
		return true;
	if (!strncmp(endpoint, "tcp://", 6))
		host = endpoint + 6;
	else if (!strncmp(endpoint, "ws://", 5))
		host = endpoint + 5;
	else
		return false;
	if (host[0] == '[') {
		colon = strchr(host, ']');
		return colon && colon - host == 4 && !strncmp(host, "[::1]", 5);
	}
	colon = strrchr(host, ':');
	n = colon ? (size_t)(colon - host) : strlen(host);
	if ((n == 9 && !strncmp(host, "localhost", 9)) || (n == 2 && !strncmp(host, "lo", 2)))
		return true;
	if (n < 5 || strncmp(host, "127.", 4) != 0)
		return false;
	/* 127.0.0.0/8, digits and dots only */
	for (size_t i = 4; i < n; i++)
		if (!isdigit((unsigned char)host[i]) && host[i] != '.')
			return false;
	return true;
}
