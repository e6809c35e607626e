/*
 * ckcm_rig.c - the POSIX port of the C99 reference rig: one UDP socket, the monotonic
 * clock, absolute deadlines, the command line and the event log. The protocol itself is
 * in rig_core.c (no OS calls there): a board port replaces this file only.
 *
 *   ckcm_rig --port P --bind ADDR --dof N --max-missed N --force-limit F --mass M
 *            [--speak-version V] [--welcome-version V]
 */
#define _POSIX_C_SOURCE 200112L

#include "rig_core.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netdb.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

/* The last stretch before a deadline is slept with clock_nanosleep on the absolute
 * deadline, which wakes closer to it than select's relative timeout. */
#define SPIN_NS 200000u

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

struct port {
    int fd;
    struct sockaddr_storage from; /* sender of the datagram being handled */
    socklen_t from_len;
    struct sockaddr_storage peer; /* the session's daemon */
    socklen_t peer_len;
    uint64_t send_errors;
};

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static void format_addr(const struct sockaddr_storage *sa, char *out, size_t cap)
{
    char ip[INET6_ADDRSTRLEN];
    if (sa->ss_family == AF_INET6) {
        const struct sockaddr_in6 *s6 = (const struct sockaddr_in6 *)(const void *)sa;
        inet_ntop(AF_INET6, &s6->sin6_addr, ip, sizeof ip);
        snprintf(out, cap, "[%s]:%u", ip, (unsigned)ntohs(s6->sin6_port));
    } else {
        const struct sockaddr_in *s4 = (const struct sockaddr_in *)(const void *)sa;
        inet_ntop(AF_INET, &s4->sin_addr, ip, sizeof ip);
        snprintf(out, cap, "%s:%u", ip, (unsigned)ntohs(s4->sin_port));
    }
}

static void port_send(void *ctx, const uint8_t *buf, size_t len, int to_sender)
{
    struct port *p = ctx;
    const struct sockaddr_storage *to = to_sender ? &p->from : &p->peer;
    socklen_t to_len = to_sender ? p->from_len : p->peer_len;
    if (to_len == 0) return;
    if (sendto(p->fd, buf, len, 0, (const struct sockaddr *)(const void *)to, to_len) < 0)
        p->send_errors++;
}

static void port_adopt(void *ctx)
{
    struct port *p = ctx;
    char addr[64];
    p->peer = p->from;
    p->peer_len = p->from_len;
    format_addr(&p->peer, addr, sizeof addr);
    printf("ckcm_rig peer %s\n", addr);
    fflush(stdout);
}

static void port_event(void *ctx, const char *line)
{
    (void)ctx;
    printf("ckcm_rig %s\n", line);
    fflush(stdout);
}

static void usage(void)
{
    fprintf(stderr, "usage: ckcm_rig [--port P] [--bind ADDR] [--dof N] [--max-missed N]\n"
                    "                [--force-limit F] [--mass M] [--speak-version V]\n"
                    "                [--welcome-version V]\n");
}

static int parse_long(const char *name, const char *text, long lo, long hi, long *out)
{
    char *end;
    long v;
    errno = 0;
    v = strtol(text, &end, 10);
    if (errno != 0 || *end != '\0' || end == text || v < lo || v > hi) {
        fprintf(stderr, "ckcm_rig: %s must be an integer in %ld..%ld, got '%s'\n", name, lo, hi, text);
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_double(const char *name, const char *text, double *out)
{
    char *end;
    double v;
    errno = 0;
    v = strtod(text, &end);
    if (errno != 0 || *end != '\0' || end == text || !(v > 0.0) || v > 1e12) {
        fprintf(stderr, "ckcm_rig: %s must be a positive finite number, got '%s'\n", name, text);
        return -1;
    }
    *out = v;
    return 0;
}

static int open_socket(const char *bind_addr, long port_no)
{
    struct addrinfo hints, *res = NULL;
    char service[16];
    int fd, rc;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICHOST | AI_NUMERICSERV;
    sprintf(service, "%ld", port_no);
    rc = getaddrinfo(bind_addr, service, &hints, &res);
    if (rc != 0 || res == NULL) {
        fprintf(stderr, "ckcm_rig: --bind must be a numeric IP address, got '%s': %s\n", bind_addr,
                gai_strerror(rc));
        return -1;
    }
    fd = socket(res->ai_family, SOCK_DGRAM, 0);
    if (fd < 0 || bind(fd, res->ai_addr, res->ai_addrlen) < 0) {
        fprintf(stderr, "ckcm_rig: cannot bind %s:%ld: %s\n", bind_addr, port_no, strerror(errno));
        if (fd >= 0) close(fd);
        freeaddrinfo(res);
        return -1;
    }
    freeaddrinfo(res);
    return fd;
}

/* Reads every datagram waiting, without blocking. */
static void drain(struct port *p, struct rig *rig)
{
    uint8_t buf[2048];
    for (;;) {
        ssize_t got;
        p->from_len = sizeof p->from;
        got = recvfrom(p->fd, buf, sizeof buf, MSG_DONTWAIT, (struct sockaddr *)(void *)&p->from,
                       &p->from_len);
        if (got < 0) return;
        /* A datagram longer than the buffer arrives cut to its size: still > 512, dropped. */
        rig_receive(rig, buf, (size_t)got, now_ns());
    }
}

/* Waits until the absolute deadline, handling datagrams as they arrive. */
static void wait_until(struct port *p, struct rig *rig, uint64_t deadline)
{
    for (;;) {
        uint64_t now = now_ns();
        fd_set readable;
        struct timespec timeout;
        uint64_t left;
        if (stop_requested || now >= deadline) break;
        left = deadline - now;
        if (left <= SPIN_NS) {
            struct timespec at;
            at.tv_sec = (time_t)(deadline / 1000000000u);
            at.tv_nsec = (long)(deadline % 1000000000u);
            clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, NULL);
            break;
        }
        left -= SPIN_NS;
        timeout.tv_sec = (time_t)(left / 1000000000u);
        timeout.tv_nsec = (long)(left % 1000000000u);
        FD_ZERO(&readable);
        FD_SET(p->fd, &readable);
        if (pselect(p->fd + 1, &readable, NULL, NULL, &timeout, NULL) > 0) drain(p, rig);
    }
    drain(p, rig);
}

int main(int argc, char **argv)
{
    struct rig_config cfg;
    struct rig_ops ops;
    static struct rig rig;
    struct port port;
    struct sigaction sa;
    struct sockaddr_storage local;
    socklen_t local_len = sizeof local;
    const char *bind_addr = "127.0.0.1";
    long port_no = 7700, v;
    double force_limit = 100.0;
    char addr[64];
    unsigned j;
    int i;

    memset(&cfg, 0, sizeof cfg);
    cfg.dof = 2;
    cfg.max_missed_cap = 20;
    cfg.mass = 1.0;
    cfg.period_min_ns = 100000u;     /* 10 kHz */
    cfg.period_max_ns = 100000000u;  /* 10 Hz */
    cfg.modes = 3;                   /* rig-clocked and lockstep */
    cfg.speak_version = RIG_PROTOCOL_VERSION;
    cfg.welcome_version = RIG_PROTOCOL_VERSION;

    for (i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) { usage(); return 0; }
        if (val == NULL) { fprintf(stderr, "ckcm_rig: %s needs a value\n", arg); usage(); return 64; }
        i++;
        if (strcmp(arg, "--port") == 0) {
            if (parse_long("--port", val, 0, 65535, &port_no)) return 64;
        } else if (strcmp(arg, "--bind") == 0) {
            bind_addr = val;
        } else if (strcmp(arg, "--dof") == 0) {
            if (parse_long("--dof", val, 1, RIG_MAX_DOF, &v)) return 64;
            cfg.dof = (unsigned)v;
        } else if (strcmp(arg, "--max-missed") == 0) {
            if (parse_long("--max-missed", val, 1, 65535, &v)) return 64;
            cfg.max_missed_cap = (uint16_t)v;
        } else if (strcmp(arg, "--force-limit") == 0) {
            if (parse_double("--force-limit", val, &force_limit)) return 64;
        } else if (strcmp(arg, "--mass") == 0) {
            if (parse_double("--mass", val, &cfg.mass)) return 64;
        } else if (strcmp(arg, "--speak-version") == 0) {
            if (parse_long("--speak-version", val, 1, 65535, &v)) return 64;
            cfg.speak_version = (uint16_t)v;
        } else if (strcmp(arg, "--welcome-version") == 0) {
            if (parse_long("--welcome-version", val, 1, 65535, &v)) return 64;
            cfg.welcome_version = (uint16_t)v;
        } else {
            fprintf(stderr, "ckcm_rig: unknown argument '%s'\n", arg);
            usage();
            return 64;
        }
    }
    for (j = 0; j < RIG_MAX_DOF; j++) cfg.force_limit[j] = force_limit;

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);

    memset(&port, 0, sizeof port);
    port.fd = open_socket(bind_addr, port_no);
    if (port.fd < 0) return 1;
    getsockname(port.fd, (struct sockaddr *)(void *)&local, &local_len);
    format_addr(&local, addr, sizeof addr);

    ops.send = port_send;
    ops.adopt_peer = port_adopt;
    ops.event = port_event;
    ops.ctx = &port;
    rig_init(&rig, &cfg, &ops);

    printf("ckcm_rig listening on %s dof=%u max_missed=%u force_limit=%g mass=%g\n", addr,
           cfg.dof, (unsigned)cfg.max_missed_cap, force_limit, cfg.mass);
    fflush(stdout);

    while (!stop_requested) {
        uint64_t deadline = rig_tick(&rig, now_ns());
        wait_until(&port, &rig, deadline);
    }

    printf("ckcm_rig counters state=%s received=%lu states_sent=%lu commands_applied=%lu "
           "missed=%lu late=%lu malformed=%lu malformed_session=%lu refused=%lu sessions=%lu "
           "latches=%lu overruns=%lu send_errors=%lu drops=",
           rig_state_name(rig.state), (unsigned long)rig.counters.received,
           (unsigned long)rig.counters.states_sent, (unsigned long)rig.counters.commands_applied,
           (unsigned long)rig.counters.misses_lifetime, (unsigned long)rig.counters.late_lifetime,
           (unsigned long)rig.counters.malformed_lifetime, (unsigned long)rig.malformed_total,
           (unsigned long)rig.counters.refused, (unsigned long)rig.counters.sessions,
           (unsigned long)rig.counters.latches, (unsigned long)rig.counters.overruns,
           (unsigned long)port.send_errors);
    for (j = 0; j < RIG_DROP_KINDS; j++)
        printf("%s%lu", j ? "," : "", (unsigned long)rig.counters.drops[j]);
    printf("\n");
    fflush(stdout);
    close(port.fd);
    return 0;
}
