/*
 * rig_core.h - the rig side of the ckcm rig protocol, version 1 (docs/rig-protocol.md):
 * the datagram codec, the CRC-32, the checks of section 3, the session state machine of
 * section 4, rig-clocked (section 5) and lockstep (section 6) modes, around a trivial
 * plant (a double integrator per joint).
 *
 * This part is portable C99 with no operating-system calls: it never reads a clock and
 * never touches a socket. The board port (ckcm_rig.c is the POSIX one) gives it the time
 * in nanoseconds and the datagrams it receives, and sends what it asks to send.
 */
#ifndef CKCM_RIG_CORE_H
#define CKCM_RIG_CORE_H

#include <stddef.h>
#include <stdint.h>

#define RIG_MAX_DOF 8
#define RIG_MAX_DATAGRAM 512
#define RIG_PROTOCOL_VERSION 1

/* Message types (section 2). */
enum rig_msg_type {
    RIG_HELLO = 1,
    RIG_WELCOME = 2,
    RIG_REFUSE = 3,
    RIG_START = 4,
    RIG_STOP = 5,
    RIG_RESET = 6,
    RIG_BYE = 7,
    RIG_KEEPALIVE = 8,
    RIG_STATE = 16,
    RIG_COMMAND = 17
};

/* REFUSE reasons (section 2). */
enum rig_refuse_reason {
    RIG_REFUSE_VERSION = 1,
    RIG_REFUSE_DOF = 2,
    RIG_REFUSE_MODE = 3,
    RIG_REFUSE_PERIOD = 4,
    RIG_REFUSE_BUSY = 5,
    RIG_REFUSE_FORCE_LIMIT = 6,
    RIG_REFUSE_OTHER = 7
};

/* The rig's states (section 4). */
enum rig_state { RIG_UNCONNECTED = 0, RIG_IDLE, RIG_ACTIVE, RIG_LATCHED };

enum rig_mode { RIG_MODE_NONE = 0, RIG_MODE_RIG_CLOCKED = 1, RIG_MODE_LOCKSTEP = 2 };

/* Why a datagram was dropped: one counter per check of section 3, plus the two drops of
 * section 5's table that are also counted in malformed_total. */
enum rig_drop {
    RIG_DROP_SIZE = 0,
    RIG_DROP_MAGIC,
    RIG_DROP_VERSION,
    RIG_DROP_CRC,
    RIG_DROP_LENGTH,
    RIG_DROP_TYPE,
    RIG_DROP_DOF,
    RIG_DROP_BODY,
    RIG_DROP_FIELD,
    RIG_DROP_SESSION,
    RIG_DROP_FUTURE_SEQUENCE,
    RIG_DROP_KINDS
};

/* What the port does for the core. */
struct rig_ops {
    /* Sends one datagram: to the sender of the datagram being handled when to_sender is
     * non-zero (answers to a HELLO), else to the session's peer. */
    void (*send)(void *ctx, const uint8_t *buf, size_t len, int to_sender);
    /* The sender of the datagram being handled becomes the session's peer. */
    void (*adopt_peer)(void *ctx);
    /* One event line (no newline), for the log. */
    void (*event)(void *ctx, const char *line);
    void *ctx;
};

struct rig_config {
    unsigned dof;               /* n, 1-8 */
    uint16_t max_missed_cap;    /* the rig's own cap on N */
    double force_limit[RIG_MAX_DOF]; /* actuator limit per joint, N */
    double mass;                /* kg, per joint */
    uint32_t period_min_ns;     /* accepted HELLO periods */
    uint32_t period_max_ns;
    uint8_t modes;              /* bit 0 rig-clocked, bit 1 lockstep */
    uint16_t speak_version;     /* 1; another value makes the rig refuse version-1 HELLOs */
    uint16_t welcome_version;   /* header version of WELCOME and STATE (1 unless testing) */
};

struct rig_counters {
    uint64_t received;
    uint64_t states_sent;
    uint64_t commands_applied;
    uint64_t misses_lifetime;
    uint64_t late_lifetime;
    uint64_t malformed_lifetime;
    uint64_t drops[RIG_DROP_KINDS];
    uint64_t refused;
    uint64_t sessions;
    uint64_t latches;
    uint64_t overruns;          /* periods the port woke too late for (see rig_tick) */
};

struct rig {
    struct rig_config cfg;
    struct rig_ops ops;

    enum rig_state state;
    int latch_remembered;       /* a latch survives the end of a session (section 4) */
    uint8_t latch_reason;

    /* The session. */
    int has_session;
    uint32_t session;
    enum rig_mode mode;
    uint16_t n_missed;          /* N = min(HELLO's, cap) */
    uint32_t period_ns;
    uint64_t last_heard_ns;     /* last valid datagram of the session */
    uint64_t last_command_ns;   /* lockstep liveness */

    /* The STATE stream. */
    uint64_t next_seq;          /* sequence of the next STATE */
    int sent_in_run;            /* a STATE was sent since START (ACTIVE) */
    uint64_t last_sent_seq;
    uint64_t next_tick_ns;      /* rig-clocked: absolute deadline of the next STATE */
    uint8_t kept_state[RIG_MAX_DATAGRAM]; /* lockstep: the last STATE, for a resend */
    size_t kept_state_len;

    /* The command kept for the current period (rig-clocked). */
    int has_kept;
    uint64_t kept_stamp;
    uint64_t kept_arrival_ns;
    uint8_t kept_mode;
    double kept_force[RIG_MAX_DOF];

    /* Echo (section 7). */
    uint64_t echo_stamp;
    uint64_t echo_arrival_ns;

    /* Per-run counters carried in STATE. */
    uint16_t misses_in_row;
    uint32_t missed_total;
    uint32_t late_total;
    uint32_t malformed_total;   /* since WELCOME */
    uint64_t answered;          /* answered_sequence of the next STATE */

    /* The plant: m q'' = f per joint. */
    double q[RIG_MAX_DOF];
    double v[RIG_MAX_DOF];
    double force[RIG_MAX_DOF];  /* applied over the current period */
    int holding;

    struct rig_counters counters;
};

uint32_t rig_crc32(const uint8_t *data, size_t len);

void rig_init(struct rig *rig, const struct rig_config *cfg, const struct rig_ops *ops);

/* Handles one received datagram of len bytes (len may exceed 512: it is then dropped),
 * which arrived at now_ns on the rig's monotonic clock. */
void rig_receive(struct rig *rig, const uint8_t *buf, size_t len, uint64_t now_ns);

/* Runs what is due at now_ns: the periods of rig-clocked mode, the liveness timeouts.
 * Returns the next time it must be called (absolute, ns). */
uint64_t rig_tick(struct rig *rig, uint64_t now_ns);

const char *rig_state_name(enum rig_state state);

#endif
