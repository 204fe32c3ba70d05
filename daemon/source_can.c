/* can: a SocketCAN CAN_RAW socket on [source] interface, classic and FD frames, error frames
 * enabled, decoded by common/io/can_decode.h (the frame mapping is documented there and in
 * etc/gearwatch.conf). The socket is read non-blocking; SO_RXQ_OVFL reports frames the
 * kernel dropped for a full receive queue, which become a gap. ENETDOWN / ENODEV mean the
 * interface is lost: the acquisition thread reopens it with backoff.
 *
 * The reader works on any descriptor that delivers one can_frame (16 bytes) or canfd_frame
 * (72 bytes) per read, so the tests drive it through socketpair(AF_UNIX, SOCK_SEQPACKET);
 * there a zero-length read (peer closed) is the end of the stream. */
#include <errno.h>
#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "source.h"

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

struct can_src {
	int fd;
	bool socket_can;          /* a real CAN_RAW socket (vs a test descriptor) */
	struct gw_can_decoder *dec;
	uint32_t kernel_drops;    /* last SO_RXQ_OVFL value */
};

static void publish_counters(struct gw_source *s, const struct can_src *c)
{
	const struct gw_can_counters *k = gw_can_decoder_counters(c->dec);

	/* field by field: the main loop reads them while this thread writes */
	gw_source_stat_set(&s->stats, can.frames, k->frames);
	gw_source_stat_set(&s->stats, can.accel_frames, k->accel_frames);
	gw_source_stat_set(&s->stats, can.tacho_frames, k->tacho_frames);
	gw_source_stat_set(&s->stats, can.lost_frames, k->lost_frames);
	gw_source_stat_set(&s->stats, can.lost_samples, k->lost_samples);
	gw_source_stat_set(&s->stats, can.lost_tacho, k->lost_tacho);
	gw_source_stat_set(&s->stats, can.unknown_ids, k->unknown_ids);
	gw_source_stat_set(&s->stats, can.remote, k->remote);
	gw_source_stat_set(&s->stats, can.malformed, k->malformed);
	gw_source_stat_set(&s->stats, can.error_frames, k->error_frames);
	gw_source_stat_set(&s->stats, can.bus_off, k->bus_off);
	gw_source_stat_set(&s->stats, can.pulses, k->pulses);
	gw_source_stat_set(&s->stats, can.unmatched_pulses, k->unmatched_pulses);
}

static int attach(struct gw_source *s, int fd, bool socket_can, char err[GW_ERR_MAX])
{
	struct can_src *c = calloc(1, sizeof *c);
	int r;

	if (!c) {
		close(fd);
		return -ENOMEM;
	}
	r = gw_can_decoder_new(&s->can, &c->dec, err);
	if (r < 0) {
		close(fd);
		free(c);
		return r;
	}
	c->fd = fd;
	c->socket_can = socket_can;
	if (s->rate == 0) { /* fixed at the first open (source.h): a reopen runs beside readers */
		s->rate = s->cfg.rate;
		s->channels = s->cfg.channels;
	}
	s->priv = c;
	return 0;
}

int gw_source_can_open_fd(struct gw_source *s, int fd, char err[GW_ERR_MAX])
{
	int fl = fcntl(fd, F_GETFL);

	if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0) {
		gw_errf(err, "CAN descriptor %d: %s", fd, strerror(errno));
		close(fd);
		return -EBADF;
	}
	return attach(s, fd, false, err);
}

static int can_open(struct gw_source *s, char err[GW_ERR_MAX])
{
	const char *ifname = s->cfg.interface;
	struct sockaddr_can addr = { .can_family = AF_CAN };
	struct ifreq ifr;
	int on = 1, r;
	can_err_mask_t errmask = CAN_ERR_MASK;
	struct gw_can_decoder *check;
	int fd;

	/* the mapping is configuration: refuse it before touching the bus */
	r = gw_can_decoder_new(&s->can, &check, err);
	if (r < 0)
		return r;
	gw_can_decoder_free(check);
	fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
	if (fd < 0) {
		r = -errno;
		gw_errf(err, "%s: [source] type = can: cannot create a CAN_RAW socket: %s%s",
			 s->conf_path, strerror(errno),
			 errno == EAFNOSUPPORT ? " (kernel without CAN support: modprobe can-raw)" : "");
		return r;
	}
	memset(&ifr, 0, sizeof ifr);
	memcpy(ifr.ifr_name, ifname, strnlen(ifname, IFNAMSIZ - 1));
	if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
		r = -errno;
		gw_errf(err, "%s: [source] interface: no CAN interface '%s': %s",
			 s->conf_path, ifname, strerror(errno));
		close(fd);
		return r;
	}
	addr.can_ifindex = ifr.ifr_ifindex;
	/* FD frames are accepted when the interface's MTU allows; classic ones always */
	setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
	setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errmask, sizeof errmask);
	setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);
	if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
		r = -errno;
		gw_errf(err, "%s: cannot bind to CAN interface '%s': %s", s->conf_path,
			 ifname, strerror(errno));
		close(fd);
		return r;
	}
	return attach(s, fd, true, err);
}

static int can_read(struct gw_source *s, struct gw_block *blk)
{
	struct can_src *c = s->priv;
	int result = 0;

	for (;;) {
		struct canfd_frame f;
		char ctrl[CMSG_SPACE(sizeof(uint32_t))];
		struct iovec iov = { .iov_base = &f, .iov_len = sizeof f };
		struct msghdr msg = { .msg_iov = &iov, .msg_iovlen = 1, .msg_control = ctrl,
				      .msg_controllen = sizeof ctrl };
		struct gw_can_block_info info;
		ssize_t n;

		if (blk->n_frames == 0 && gw_can_decoder_take(c->dec, blk->data, false, &info)) {
			blk->first_frame = info.first_frame;
			blk->n_frames = info.n_frames;
			blk->gap_before = info.gap_before;
			result = 1;
			break;
		}
		n = recvmsg(c->fd, &msg, MSG_DONTWAIT);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			break;
		if (n < 0) {
			gw_errf(s->err, "CAN '%s': %s", s->cfg.interface,
				 strerror(errno));
			result = -errno;
			break;
		}
		if (n == 0 && !c->socket_can) {
			/* test descriptor closed: end of stream, flush what is staged */
			if (gw_can_decoder_take(c->dec, blk->data, true, &info)) {
				blk->first_frame = info.first_frame;
				blk->n_frames = info.n_frames;
				blk->gap_before = info.gap_before;
			}
			result = -ENODATA;
			break;
		}
		for (struct cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm; cm = CMSG_NXTHDR(&msg, cm)) {
			if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SO_RXQ_OVFL) {
				uint32_t drops;

				memcpy(&drops, CMSG_DATA(cm), sizeof drops);
				if (drops != c->kernel_drops) {
					gw_source_stat_add(&s->stats, lost_frames,
							   (uint32_t)(drops - c->kernel_drops));
					c->kernel_drops = drops;
					gw_can_decoder_gap(c->dec);
				}
			}
		}
		/* A datagram longer than a canfd_frame (a CAN XL frame) arrives cut to 72 bytes
		 * with MSG_TRUNC set: it must not pass for a CAN FD frame. */
		if (!(msg.msg_flags & MSG_TRUNC) && n == CAN_MTU)
			gw_can_decoder_push(c->dec, &f, false);
		else if (!(msg.msg_flags & MSG_TRUNC) && n == CANFD_MTU)
			gw_can_decoder_push(c->dec, &f, true);
		else /* neither MTU: not a SocketCAN frame (e.g. a CAN XL frame) */
			gw_source_stat_add(&s->stats, bad_mtu, 1);
	}
	publish_counters(s, c);
	return result;
}

static int can_poll_fds(struct gw_source *s, struct pollfd *fds, int max)
{
	struct can_src *c = s->priv;

	if (max < 1)
		return 0;
	fds[0] = (struct pollfd){ .fd = c->fd, .events = POLLIN };
	return 1;
}

static void can_close(struct gw_source *s)
{
	struct can_src *c = s->priv;

	if (!c)
		return;
	close(c->fd);
	gw_can_decoder_free(c->dec);
	free(c);
	s->priv = NULL;
}

const struct gw_source_ops gw_source_can_ops = {
	.name = "can",
	.open = can_open,
	.read = can_read,
	.poll_fds = can_poll_fds,
	.close = can_close,
};
