/* One line of a can-utils `candump -l` log (the format `canplayer` reads).
 *
 *   (1436509052.249713) can0 123#11223344          classic, standard id 0x123, 4 bytes
 *   (1436509052.249800) can0 12345678#DEADBEEF     extended id (8 hex digits), 4 bytes
 *   (1436509052.249900) can0 123#R                 remote request, length 0 ("#R3": length 3)
 *   (1436509052.250000) can0 123##1001122          CAN FD: after "##" one hex digit of FD flags
 *                                                  (1 = BRS, 2 = ESI), then data (0-64 bytes,
 *                                                  a valid FD length)
 *   (1436509052.250100) can0 20000004#0004000000000000   error frame: CAN_ERR_FLAG in the id
 *   (1436509052.250200) can0 123#1122334455667788_9      classic with len8_dlc 9..15 after '_'
 * CAN XL frames ("###") are not supported (reported as malformed).
 * Blank lines and lines starting with '#' are skipped by the caller (gw_candump_parse returns
 * -ENOMSG for them). Pure; fuzzable. */
#ifndef GW_CANDUMP_H
#define GW_CANDUMP_H

#include <linux/can.h>
#include <stdbool.h>
#include <stddef.h>

struct gw_candump_rec {
	double time_s;                /* the timestamp in parentheses */
	char ifname[32];
	struct canfd_frame frame;     /* can_id with CAN_EFF_FLAG / CAN_RTR_FLAG / CAN_ERR_FLAG */
	bool fd;
};

/* 0 on success; -ENOMSG for a blank or comment line; -EINVAL with *col (0-based column of the
 * offending character) and *what (static text: what was expected) for a malformed line. */
int gw_candump_parse(const char *line, struct gw_candump_rec *rec, size_t *col,
		     const char **what);

#endif
