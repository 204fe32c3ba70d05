/* libFuzzer target: the publisher's subscription filter (gw_topic_prefix_ok), which sees
 * every byte a subscriber sends, and the topic parser it must agree with.
 *
 * The input is one subscription as it comes off the wire (without its leading 1 byte).
 * Checks: what is accepted is at most GW_TOPIC_PREFIX_MAX bytes long; an accepted
 * subscription that holds "<kind>." names a machine gw_machine_name_ok accepts, and
 * gw_topic_parse reads it as a topic of that kind; every prefix of an accepted subscription
 * is accepted too (a subscriber narrowing its subscription byte by byte is never refused
 * half-way); and each of the daemon's topic kinds followed by a valid machine name is
 * accepted. */
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "net/protocol.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const char *s = (const char *)data;
	const char *dot = memchr(s, '.', size);
	/* a copy exactly as long as the input, so that ASan sees any read past it */
	char *copy = malloc(size ? size : 1);

	if (!copy)
		return 0;
	memcpy(copy, data, size);
	if (gw_topic_prefix_ok(copy, size)) {
		enum gw_topic kind;
		const char *machine;
		size_t machine_len;

		if (size > GW_TOPIC_PREFIX_MAX)
			abort();
		for (size_t n = 0; n < size; n++)
			if (!gw_topic_prefix_ok(copy, n))
				abort();
		if (dot && (size_t)(dot - s) + 1 < size) {
			if (gw_topic_parse(copy, size, &kind, &machine, &machine_len) < 0 ||
			    !gw_machine_name_ok(machine, machine_len) ||
			    strcmp(gw_topic_kind(kind), "?") == 0)
				abort();
		}
	}
	/* the input as a machine name: our topics with it pass the filter exactly when it is a
	 * valid name */
	if (size <= GW_MACHINE_NAME_MAX) {
		for (int t = 0; t < GW_TOPIC_COUNT; t++) {
			char topic[64];
			const size_t k = strlen(gw_topic_kind((enum gw_topic)t));

			memcpy(topic, gw_topic_kind((enum gw_topic)t), k);
			topic[k] = '.';
			memcpy(topic + k + 1, data, size);
			if (size && gw_topic_prefix_ok(topic, k + 1 + size) !=
					    gw_machine_name_ok((const char *)data, size))
				abort();
		}
	}
	free(copy);
	return 0;
}
