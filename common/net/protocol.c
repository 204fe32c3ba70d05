#include "protocol.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/un.h>

static const char *const topic_kinds[GW_TOPIC_COUNT] = { "alarm", "features", "status" };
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
