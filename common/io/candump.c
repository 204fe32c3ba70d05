#include "candump.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static int hexval(char c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	c = (char)tolower((unsigned char)c);
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	return -1;
}

static bool valid_fd_len(size_t n)
{
	return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}

#define BAD(at, msg)                                                                           \
	do {                                                                                   \
		*col = (size_t)((at) - line);                                                  \
		*what = (msg);                                                                 \
		return -EINVAL;                                                                \
	} while (0)

int gw_candump_parse(const char *line, struct gw_candump_rec *rec, size_t *col,
		     const char **what)
{
	const char *p = line;
	char *end;

	memset(rec, 0, sizeof *rec);
	while (*p == ' ' || *p == '\t')
		p++;
	if (*p == '\0' || *p == '\n' || *p == '\r' || *p == '#')
		return -ENOMSG;
	if (*p != '(')
		BAD(p, "'(' opening the timestamp");
	p++;
	if (!isdigit((unsigned char)*p))
		BAD(p, "a timestamp in seconds");
	rec->time_s = strtod(p, &end);
	if (end == p || *end != ')' || !isfinite(rec->time_s))
		BAD(end, "')' closing the timestamp");
	p = end + 1;
	if (*p != ' ')
		BAD(p, "a blank before the interface name");
	p++;
	size_t n = strcspn(p, " \t\r\n");

	if (n == 0 || n >= sizeof rec->ifname)
		BAD(p, "an interface name of 1-31 characters");
	memcpy(rec->ifname, p, n);
	p += n;
	if (*p != ' ')
		BAD(p, "a blank before the frame");
	p++;

	const char *id_start = p;
	uint32_t id = 0;
	size_t digits = 0;

	while (hexval(*p) >= 0) {
		id = id << 4 | (uint32_t)hexval(*p);
		p++;
		if (++digits > 8)
			BAD(p - 1, "at most 8 hex digits of CAN id");
	}
	if (*p != '#')
		BAD(p, "'#' after the CAN id");
	if (digits == 3) {
		if (id > CAN_SFF_MASK)
			BAD(id_start, "a standard CAN id up to 7FF");
	} else if (digits == 8) {
		/* 8 digits: an extended id, or an error frame whose flag is part of the id */
		if (id & CAN_ERR_FLAG)
			id = (id & (CAN_ERR_MASK | CAN_ERR_FLAG));
		else
			id = (id & CAN_EFF_MASK) | CAN_EFF_FLAG;
	} else {
		BAD(id_start, "3 (standard) or 8 (extended) hex digits of CAN id");
	}
	p++;

	uint8_t *data = rec->frame.data;
	size_t max = CAN_MAX_DLEN;

	if (*p == '#') {
		int flags;

		rec->fd = true;
		max = CANFD_MAX_DLEN;
		p++;
		flags = hexval(*p);
		if (flags < 0)
			BAD(p, "one hex digit of CAN FD flags after '##'");
		rec->frame.flags = (uint8_t)flags;
		p++;
	} else if (*p == 'R' || *p == 'r') {
		rec->frame.can_id = id | CAN_RTR_FLAG;
		p++;
		if (isdigit((unsigned char)*p)) {
			if (*p > '8')
				BAD(p, "a remote request length 0-8");
			rec->frame.len = (uint8_t)(*p - '0');
			p++;
		}
		goto tail;
	}
	rec->frame.can_id = id;
	n = 0;
	for (int hi, lo; (hi = hexval(p[0])) >= 0;) {
		lo = hexval(p[1]);
		if (lo < 0)
			BAD(p + 1, "data as pairs of hex digits");
		if (n >= max)
			BAD(p, rec->fd ? "at most 64 data bytes" : "at most 8 data bytes");
		data[n++] = (uint8_t)((unsigned)hi << 4 | (unsigned)lo);
		p += 2;
		if (*p == '.')
			p++; /* candump's optional byte separator */
	}
	if (rec->fd && !valid_fd_len(n))
		BAD(p, "a CAN FD length (0-8, 12, 16, 20, 24, 32, 48 or 64 bytes)");
	rec->frame.len = (uint8_t)n;
	if (!rec->fd && *p == '_') {
		int dlc = hexval(p[1]);

		if (n != CAN_MAX_DLEN || dlc < 9)
			BAD(p, "'_' and a len8_dlc 9-F only after 8 data bytes");
		p += 2;
	}
tail:
	while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
		p++;
	/* newer candump logs may append a direction flag: " R" or " T" */
	if ((*p == 'R' || *p == 'T') && (p[1] == '\0' || isspace((unsigned char)p[1])))
		p++;
	while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
		p++;
	if (*p)
		BAD(p, "the end of the line after the frame");
	return 0;
}
