/* gearwatchd's service: configuration, sources, the pipeline and the one event loop.
 *
 * Start-up is strict: a bad configuration, an input that cannot be opened or an endpoint
 * that cannot be bound ends with a message and exit status 1. Then one zmq_poll loop in the
 * main thread waits on the signalfd (SIGTERM, SIGINT: stop; SIGHUP: reload), a 100 ms
 * timerfd (status, alarm repeat, watchdog), the ring's eventfd (blocks from the acquisition
 * thread, whose own wait is on the ALSA / CAN descriptors) and the XPUB socket
 * (subscriptions). Processing runs in this loop, so the block in hand is always finished
 * before a signal is handled. */
#ifndef GW_SERVICE_H
#define GW_SERVICE_H

/* Load and check path as gearwatchd would (config, inputs present, baseline, CAN mapping),
 * without opening devices. 0, or an exit status with the message printed to stderr. */
int gw_service_check_config(const char *path);

/* Run until stopped or the input ends; returns the exit status. */
int gw_service_run(const char *path);

#endif
