#define _GNU_SOURCE /* memmem */
/* libFuzzer target: the control socket's request parser (gw_ctl_parse_line), which sees
 * every byte a local client sends before the daemon acts on it.
 *
 * The input is one request line as the socket read it (without its newline).
 * Checks: an accepted request names a known command, its argument is NUL-terminated, at
 * most GW_CONTROL_LINE_MAX bytes, without blanks, empty unless the command takes one, and
 * comes from the request; a refused one has a reason that fits its buffer, is printable
 * ASCII (it goes back in a JSON reply) and says what was expected; a request longer than GW_CONTROL_LINE_MAX or with a NUL byte is refused; the
 * same request with a CR before its end parses the same way. */
#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "net/protocol.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char arg[GW_CONTROL_LINE_MAX + 1], why[GW_CONTROL_LINE_MAX + 64];
	char arg2[GW_CONTROL_LINE_MAX + 1], why2[GW_CONTROL_LINE_MAX + 64];
	enum gw_ctl_cmd cmd, cmd2;
	char *line = malloc(size + 1);
	int r, r2;

	if (!line)
		return 0;
	memcpy(line, data, size);
	memset(why, 'x', sizeof why);
	r = gw_ctl_parse_line(line, size, &cmd, arg, why);
	if (r == 0) {
		const size_t n = strnlen(arg, sizeof arg);

		if ((unsigned)cmd >= GW_CTL_COUNT || n > GW_CONTROL_LINE_MAX)
			abort();
		if (n && (!gw_ctl_cmd_takes_arg(cmd) || strpbrk(arg, " \t") ||
			  !memmem(line, size, arg, n)))
			abort();
		if (size > GW_CONTROL_LINE_MAX || memchr(line, '\0', size))
			abort();
	} else {
		if (r != -EINVAL || strnlen(why, sizeof why) == sizeof why ||
		    !strstr(why, "expected"))
			abort();
		for (const char *c = why; *c; c++)
			if (*c < 0x20 || *c > 0x7e)
				abort();
	}
	/* the line as a client on another system ends it: with CR LF */
	if (size < GW_CONTROL_LINE_MAX && !memchr(line, '\r', size)) {
		line[size] = '\r';
		r2 = gw_ctl_parse_line(line, size + 1, &cmd2, arg2, why2);
		if (r2 != r || (r == 0 && (cmd2 != cmd || strcmp(arg2, arg))))
			abort();
	}
	free(line);
	return 0;
}
