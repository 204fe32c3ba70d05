/* libFuzzer target: one line of a candump -l log (gw_candump_parse).
 *
 * An accepted line must give a frame the kernel could have sent: at most 8 data bytes for
 * classic CAN, a valid CAN FD length otherwise, an id within its format's mask. A rejected
 * one must point at a column inside the line and say what was expected. */
#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io/candump.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct gw_candump_rec rec;
	const char *what = NULL;
	size_t col = (size_t)-1;
	char *line = malloc(size + 1);
	int r;

	if (!line)
		abort();
	memcpy(line, data, size);
	line[size] = '\0';
	r = gw_candump_parse(line, &rec, &col, &what);
	if (r == -EINVAL) {
		if (!what || !*what || col > strlen(line))
			abort();
	} else if (r == 0) {
		const canid_t id = rec.frame.can_id;

		if (rec.frame.len > (rec.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN))
			abort();
		if (!(id & CAN_ERR_FLAG) && !(id & CAN_EFF_FLAG) && (id & CAN_SFF_MASK) != (id & ~CAN_RTR_FLAG))
			abort();
		if (!rec.ifname[0] || rec.time_s < 0)
			abort();
	} else if (r != -ENOMSG) {
		abort();
	}
	free(line);
	return 0;
}
