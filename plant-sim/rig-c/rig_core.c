/*
 * rig_core.c - the rig side of the ckcm rig protocol, version 1, in portable C99.
 * Written from docs/rig-protocol.md alone; the section numbers in the comments are that
 * page's. No operating-system calls here: see rig_core.h.
 */
#include "rig_core.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define HEADER_LEN 16
#define CRC_LEN 4
#define NO_SEQUENCE UINT64_MAX

/* Status bits of STATE (section 2). */
#define ST_LIMIT (1u << 2)
#define ST_HOLDING (1u << 3)
#define ST_LATCHED (1u << 4)
#define ST_ACTIVE (1u << 5)
#define ST_VELOCITY_VALID (1u << 6)

#define LATCH_MISSED 1

/* ---- little-endian byte access: explicit shifts, so the host's order never matters ---- */

static void put_u8(uint8_t *p, unsigned v) { p[0] = (uint8_t)v; }

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u64(uint8_t *p, uint64_t v)
{
    int i;
    for (i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}

/* A double goes on the wire as its IEEE-754 bits: memcpy into a uint64_t is the defined
 * way to read them in C99, then the bytes are written by shifts like any u64. */
static void put_f64(uint8_t *p, double d)
{
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    put_u64(p, bits);
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static uint64_t get_u64(const uint8_t *p)
{
    return (uint64_t)get_u32(p) | ((uint64_t)get_u32(p + 4) << 32);
}

static double get_f64(const uint8_t *p)
{
    uint64_t bits = get_u64(p);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

/* ---- CRC-32 (IEEE 802.3, reflected 0xEDB88320, init and final XOR 0xFFFFFFFF) ---- */

static uint32_t crc_table[256];
static int crc_ready;

static void crc_init(void)
{
    uint32_t i, c;
    int k;
    for (i = 0; i < 256; i++) {
        c = i;
        for (k = 0; k < 8; k++) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_table[i] = c;
    }
    crc_ready = 1;
}

uint32_t rig_crc32(const uint8_t *data, size_t len)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    if (!crc_ready) crc_init();
    for (i = 0; i < len; i++) c = crc_table[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

/* ---- datagram building ---- */

/* Body length of a type for n joints (section 2); 0 for an unknown type. */
static size_t body_len(unsigned type, unsigned n)
{
    switch (type) {
    case RIG_HELLO: return 16 + 8 * (size_t)n;
    case RIG_WELCOME: return 16 + 8 * (size_t)n;
    case RIG_REFUSE: return 16;
    case RIG_START: return 8 + 8 * (size_t)n;
    case RIG_STOP:
    case RIG_RESET:
    case RIG_BYE:
    case RIG_KEEPALIVE: return 8;
    case RIG_STATE: return 56 + 24 * (size_t)n;
    case RIG_COMMAND: return 24 + 8 * (size_t)n;
    default: return 0;
    }
}

/* Writes the header for a body of body_bytes and returns the total length. */
static size_t begin(uint8_t *buf, uint16_t version, unsigned type, uint32_t session,
                    size_t body_bytes, unsigned dof)
{
    size_t total = HEADER_LEN + body_bytes + CRC_LEN;
    memset(buf, 0, total);
    buf[0] = 'C';
    buf[1] = 'K';
    buf[2] = 'C';
    buf[3] = 'M';
    put_u16(buf + 4, version);
    put_u8(buf + 6, type);
    put_u8(buf + 7, 0);
    put_u32(buf + 8, session);
    put_u16(buf + 12, (uint16_t)total);
    put_u8(buf + 14, dof);
    put_u8(buf + 15, 0);
    return total;
}

static void finish(uint8_t *buf, size_t total)
{
    put_u32(buf + total - CRC_LEN, rig_crc32(buf, total - CRC_LEN));
}

static void event(struct rig *rig, const char *line)
{
    if (rig->ops.event) rig->ops.event(rig->ops.ctx, line);
}

static const char *mode_name(enum rig_mode mode)
{
    return mode == RIG_MODE_LOCKSTEP ? "lockstep" : mode == RIG_MODE_RIG_CLOCKED ? "rig_clocked" : "none";
}

const char *rig_state_name(enum rig_state state)
{
    switch (state) {
    case RIG_UNCONNECTED: return "UNCONNECTED";
    case RIG_IDLE: return "IDLE";
    case RIG_ACTIVE: return "ACTIVE";
    case RIG_LATCHED: return "LATCHED";
    }
    return "?";
}

static void send_refuse(struct rig *rig, uint16_t reason, uint32_t session, uint64_t echo)
{
    uint8_t buf[64];
    char line[128];
    /* Section 9: a REFUSE keeps the version-1 layout in every version, so it always goes
     * out as version 1 and says in rig_version which version the rig speaks. */
    size_t total = begin(buf, RIG_PROTOCOL_VERSION, RIG_REFUSE, session, 16, rig->cfg.dof);
    put_u16(buf + HEADER_LEN + 0, reason);
    put_u16(buf + HEADER_LEN + 2, rig->cfg.speak_version);
    put_u64(buf + HEADER_LEN + 8, echo);
    finish(buf, total);
    rig->ops.send(rig->ops.ctx, buf, total, 1);
    rig->counters.refused++;
    sprintf(line, "refused reason=%u session=%08lx", (unsigned)reason, (unsigned long)session);
    event(rig, line);
}

static void send_welcome(struct rig *rig)
{
    uint8_t buf[RIG_MAX_DATAGRAM];
    unsigned j, n = rig->cfg.dof;
    uint8_t *b = buf + HEADER_LEN;
    size_t total = begin(buf, rig->cfg.welcome_version, RIG_WELCOME, rig->session,
                         body_len(RIG_WELCOME, n), n);
    put_u8(b + 0, rig->cfg.modes);
    put_u8(b + 1, 1); /* capabilities: velocities are measured (the plant knows them) */
    put_u16(b + 2, rig->n_missed);
    put_u32(b + 4, rig->period_ns);
    put_u64(b + 8, rig->echo_stamp);
    for (j = 0; j < n; j++) put_f64(b + 16 + 8 * j, rig->cfg.force_limit[j]);
    finish(buf, total);
    rig->ops.send(rig->ops.ctx, buf, total, 1);
}

static void send_state(struct rig *rig, uint64_t now_ns, int clipped)
{
    uint8_t *buf = rig->kept_state;
    uint8_t *b = buf + HEADER_LEN;
    unsigned j, n = rig->cfg.dof;
    unsigned status = ST_VELOCITY_VALID;
    uint64_t hold = 0;
    size_t total = begin(buf, rig->cfg.welcome_version, RIG_STATE, rig->session,
                         body_len(RIG_STATE, n), n);
    if (rig->state == RIG_ACTIVE) status |= ST_ACTIVE;
    if (rig->state == RIG_LATCHED) status |= ST_LATCHED;
    if (rig->holding) status |= ST_HOLDING;
    if (clipped) status |= ST_LIMIT;
    if (rig->echo_arrival_ns != 0 && now_ns >= rig->echo_arrival_ns)
        hold = now_ns - rig->echo_arrival_ns;
    if (hold > 0xFFFFFFFFu) hold = 0xFFFFFFFFu;

    put_u64(b + 0, rig->next_seq);
    put_u64(b + 8, now_ns);
    put_u64(b + 16, rig->answered);
    put_u64(b + 24, rig->echo_stamp);
    put_u32(b + 32, (uint32_t)hold);
    put_u16(b + 36, (uint16_t)status);
    put_u16(b + 38, rig->misses_in_row);
    put_u32(b + 40, rig->missed_total);
    put_u32(b + 44, rig->late_total);
    put_u32(b + 48, rig->malformed_total);
    put_u8(b + 52, rig->state == RIG_LATCHED ? rig->latch_reason : 0);
    for (j = 0; j < n; j++) {
        put_f64(b + 56 + 8 * j, rig->q[j]);
        put_f64(b + 56 + 8 * n + 8 * j, rig->v[j]);
        put_f64(b + 56 + 16 * n + 8 * j, rig->force[j]);
    }
    finish(buf, total);
    rig->kept_state_len = total;
    rig->ops.send(rig->ops.ctx, buf, total, 0);

    rig->last_sent_seq = rig->next_seq;
    rig->next_seq++;
    if (rig->state == RIG_ACTIVE) rig->sent_in_run = 1;
    rig->answered = NO_SEQUENCE;
    rig->counters.states_sent++;
}

/* ---- the plant: m q'' = f per joint, semi-implicit Euler at the period ---- */

static void plant_step(struct rig *rig)
{
    double dt = (double)rig->period_ns * 1e-9;
    unsigned j;
    for (j = 0; j < rig->cfg.dof; j++) {
        if (rig->holding) {
            rig->v[j] = 0.0;
        } else {
            rig->v[j] += rig->force[j] / rig->cfg.mass * dt;
            rig->q[j] += rig->v[j] * dt;
        }
    }
}

/* The safe state: zero force, brakes on. */
static void safe_state(struct rig *rig)
{
    unsigned j;
    for (j = 0; j < RIG_MAX_DOF; j++) {
        rig->force[j] = 0.0;
        rig->v[j] = 0.0;
    }
    rig->holding = 1;
}

/* Applies a command's mode and force (clipped to the rig's limit); returns 1 if clipped. */
static int apply(struct rig *rig, uint8_t mode, const double *force)
{
    unsigned j;
    int clipped = 0;
    for (j = 0; j < rig->cfg.dof; j++) {
        double f = 0.0, lim = rig->cfg.force_limit[j];
        if (mode == 0) {
            f = force[j];
            if (f > lim) { f = lim; clipped = 1; }
            if (f < -lim) { f = -lim; clipped = 1; }
        }
        rig->force[j] = f;
    }
    rig->holding = mode == 1;
    return clipped;
}

static void latch(struct rig *rig, uint8_t reason)
{
    rig->state = RIG_LATCHED;
    rig->latch_remembered = 1;
    rig->latch_reason = reason;
    rig->has_kept = 0;
    rig->counters.latches++;
}

static void stop_run(struct rig *rig)
{
    rig->state = RIG_IDLE;
    rig->has_kept = 0;
    safe_state(rig);
}

static void close_session(struct rig *rig, const char *why)
{
    char line[96];
    if (rig->state == RIG_ACTIVE) stop_run(rig);
    safe_state(rig);
    rig->state = RIG_UNCONNECTED;
    rig->has_session = 0;
    sprintf(line, "session_closed session=%08lx why=%s latched=%d", (unsigned long)rig->session,
            why, rig->latch_remembered);
    event(rig, line);
}

/* ---- receiving ---- */

static void drop(struct rig *rig, enum rig_drop kind)
{
    rig->counters.drops[kind]++;
    rig->counters.malformed_lifetime++;
    if (rig->malformed_total < UINT32_MAX) rig->malformed_total++;
}

static int all_finite(const uint8_t *p, unsigned n)
{
    unsigned j;
    for (j = 0; j < n; j++)
        if (!isfinite(get_f64(p + 8 * j))) return 0;
    return 1;
}

static void handle_hello(struct rig *rig, const uint8_t *b, uint32_t session, uint64_t now_ns)
{
    unsigned mode = b[0], j, n = rig->cfg.dof;
    uint16_t n_req = get_u16(b + 2);
    uint32_t period = get_u32(b + 4);
    uint64_t stamp = get_u64(b + 8);
    char line[160];

    if (rig->has_session && session == rig->session) {
        /* The first WELCOME may have been lost: answer again, change nothing else. */
        rig->ops.adopt_peer(rig->ops.ctx);
        rig->last_heard_ns = now_ns;
        send_welcome(rig);
        return;
    }
    if (rig->state == RIG_ACTIVE) { send_refuse(rig, RIG_REFUSE_BUSY, session, stamp); return; }
    if (!(rig->cfg.modes & (1u << (mode - 1)))) { send_refuse(rig, RIG_REFUSE_MODE, session, stamp); return; }
    if (period < rig->cfg.period_min_ns || period > rig->cfg.period_max_ns) {
        send_refuse(rig, RIG_REFUSE_PERIOD, session, stamp);
        return;
    }
    for (j = 0; j < n; j++) {
        double lim = get_f64(b + 16 + 8 * j);
        if (!isfinite(lim) || lim <= 0.0) { send_refuse(rig, RIG_REFUSE_FORCE_LIMIT, session, stamp); return; }
    }
    if (n_req == 0) { send_refuse(rig, RIG_REFUSE_OTHER, session, stamp); return; }

    rig->has_session = 1;
    rig->session = session;
    rig->mode = (enum rig_mode)mode;
    rig->n_missed = n_req < rig->cfg.max_missed_cap ? n_req : rig->cfg.max_missed_cap;
    rig->period_ns = period;
    rig->ops.adopt_peer(rig->ops.ctx);
    rig->state = rig->latch_remembered ? RIG_LATCHED : RIG_IDLE;
    if (!rig->latch_remembered) safe_state(rig);
    rig->next_seq = 0;
    rig->sent_in_run = 0;
    rig->has_kept = 0;
    rig->answered = NO_SEQUENCE;
    rig->misses_in_row = 0;
    rig->missed_total = 0;
    rig->late_total = 0;
    rig->malformed_total = 0;
    rig->echo_stamp = stamp;
    rig->echo_arrival_ns = now_ns;
    rig->last_heard_ns = now_ns;
    rig->next_tick_ns = now_ns + period;
    rig->counters.sessions++;
    send_welcome(rig);
    sprintf(line, "session id=%08lx mode=%s max_missed=%u period_ns=%lu state=%s",
            (unsigned long)session, mode_name(rig->mode), (unsigned)rig->n_missed,
            (unsigned long)period, rig_state_name(rig->state));
    event(rig, line);
    if (rig->mode == RIG_MODE_LOCKSTEP) send_state(rig, now_ns, 0);
}

static void count_late(struct rig *rig)
{
    if (rig->late_total < UINT32_MAX) rig->late_total++;
    rig->counters.late_lifetime++;
}

static void handle_command(struct rig *rig, const uint8_t *b, uint64_t now_ns)
{
    uint64_t seq = get_u64(b + 0), stamp = get_u64(b + 8);
    uint8_t mode = b[16];
    double force[RIG_MAX_DOF];
    unsigned j;

    rig->last_command_ns = now_ns;
    if (rig->state != RIG_ACTIVE) { count_late(rig); return; }
    for (j = 0; j < rig->cfg.dof; j++) force[j] = get_f64(b + 24 + 8 * j);

    if (rig->mode == RIG_MODE_LOCKSTEP) {
        if (rig->sent_in_run && seq == rig->last_sent_seq) {
            int clipped = apply(rig, mode, force);
            rig->echo_stamp = stamp;
            rig->echo_arrival_ns = now_ns;
            plant_step(rig);
            rig->answered = seq;
            rig->counters.commands_applied++;
            send_state(rig, now_ns, clipped);
        } else if (rig->sent_in_run && rig->last_sent_seq > 0 && seq == rig->last_sent_seq - 1) {
            rig->ops.send(rig->ops.ctx, rig->kept_state, rig->kept_state_len, 0);
        } else {
            count_late(rig);
        }
        return;
    }

    if (!rig->sent_in_run || seq > rig->last_sent_seq) { drop(rig, RIG_DROP_FUTURE_SEQUENCE); return; }
    if (seq < rig->last_sent_seq) { count_late(rig); return; }
    if (rig->has_kept && stamp <= rig->kept_stamp) return;
    rig->has_kept = 1;
    rig->kept_stamp = stamp;
    rig->kept_arrival_ns = now_ns;
    rig->kept_mode = mode;
    memcpy(rig->kept_force, force, sizeof force);
}

static void handle_session_datagram(struct rig *rig, unsigned type, const uint8_t *b, uint64_t now_ns)
{
    uint64_t stamp = get_u64(b);
    unsigned j;
    char line[96];

    rig->last_heard_ns = now_ns;
    if (type == RIG_COMMAND) { handle_command(rig, b, now_ns); return; }
    if (type == RIG_BYE) { close_session(rig, "bye"); return; }

    rig->echo_stamp = stamp;
    rig->echo_arrival_ns = now_ns;
    switch (type) {
    case RIG_START:
        if (rig->state == RIG_IDLE) {
            rig->state = RIG_ACTIVE;
            for (j = 0; j < rig->cfg.dof; j++) {
                rig->q[j] = get_f64(b + 8 + 8 * j);
                rig->v[j] = 0.0;
                rig->force[j] = 0.0;
            }
            rig->holding = 0;
            rig->next_seq = 0;
            rig->sent_in_run = 0;
            rig->has_kept = 0;
            rig->misses_in_row = 0;
            rig->missed_total = 0;
            rig->late_total = 0;
            rig->last_command_ns = now_ns;
            sprintf(line, "start session=%08lx mode=%s", (unsigned long)rig->session, mode_name(rig->mode));
            event(rig, line);
        } else if (rig->state == RIG_LATCHED) {
            event(rig, "start_refused latched=1");
        }
        break;
    case RIG_STOP:
        if (rig->state == RIG_ACTIVE) {
            stop_run(rig);
            event(rig, "stop");
        }
        break;
    case RIG_RESET:
        if (rig->state == RIG_LATCHED || rig->state == RIG_ACTIVE) {
            stop_run(rig);
            rig->latch_remembered = 0;
            rig->latch_reason = 0;
            rig->misses_in_row = 0;
            event(rig, "reset");
        }
        break;
    default: /* KEEPALIVE: the echo and the liveness timer are all it changes */
        return;
    }
    /* Lockstep sends no STATE on its own: START, STOP and RESET are acknowledged at once.
     * A rig-clocked rig acknowledges with its next periodic STATE. */
    if (rig->mode == RIG_MODE_LOCKSTEP) send_state(rig, now_ns, 0);
}

void rig_receive(struct rig *rig, const uint8_t *buf, size_t len, uint64_t now_ns)
{
    unsigned version, type, dof;
    uint32_t session;
    const uint8_t *b = buf + HEADER_LEN;

    rig->counters.received++;
    /* 1. size */
    if (len < 20 || len > RIG_MAX_DATAGRAM) { drop(rig, RIG_DROP_SIZE); return; }
    /* 2. magic */
    if (buf[0] != 'C' || buf[1] != 'K' || buf[2] != 'C' || buf[3] != 'M') { drop(rig, RIG_DROP_MAGIC); return; }
    version = get_u16(buf + 4);
    type = buf[6];
    session = get_u32(buf + 8);
    /* 3. version; a HELLO of another version is answered (the first 12 bytes are stable) */
    if (rig->cfg.speak_version != RIG_PROTOCOL_VERSION && type == RIG_HELLO) {
        send_refuse(rig, RIG_REFUSE_VERSION, session, 0);
        return;
    }
    if (version != RIG_PROTOCOL_VERSION) {
        if (type == RIG_HELLO) send_refuse(rig, RIG_REFUSE_VERSION, session, 0);
        else drop(rig, RIG_DROP_VERSION);
        return;
    }
    /* 4. CRC over all but the trailer of what arrived (the length field is checked next) */
    if (rig_crc32(buf, len - CRC_LEN) != get_u32(buf + len - CRC_LEN)) { drop(rig, RIG_DROP_CRC); return; }
    /* 5. length */
    if (get_u16(buf + 12) != len) { drop(rig, RIG_DROP_LENGTH); return; }
    /* 6. type: only the ones a daemon sends can come to a rig */
    if (type != RIG_HELLO && type != RIG_START && type != RIG_STOP && type != RIG_RESET &&
        type != RIG_BYE && type != RIG_KEEPALIVE && type != RIG_COMMAND) {
        drop(rig, RIG_DROP_TYPE);
        return;
    }
    /* 7. dof */
    dof = buf[14];
    if (dof < 1 || dof > RIG_MAX_DOF) { drop(rig, RIG_DROP_DOF); return; }
    if (dof != rig->cfg.dof) {
        if (type == RIG_HELLO) send_refuse(rig, RIG_REFUSE_DOF, session, len >= HEADER_LEN + 16 + CRC_LEN ? get_u64(b + 8) : 0);
        else drop(rig, RIG_DROP_DOF);
        return;
    }
    /* 8. body length */
    if (len != HEADER_LEN + body_len(type, dof) + CRC_LEN) { drop(rig, RIG_DROP_BODY); return; }
    /* 9. fields */
    if (type == RIG_HELLO && b[0] != 1 && b[0] != 2) { drop(rig, RIG_DROP_FIELD); return; }
    if (type == RIG_COMMAND && (b[16] > 2 || (b[16] == 0 && !all_finite(b + 24, dof)))) {
        drop(rig, RIG_DROP_FIELD);
        return;
    }
    if (type == RIG_START && !all_finite(b + 8, dof)) { drop(rig, RIG_DROP_FIELD); return; }
    /* 10. session (a HELLO is judged by section 4) */
    if (type == RIG_HELLO) { handle_hello(rig, b, session, now_ns); return; }
    if (!rig->has_session || session != rig->session) { drop(rig, RIG_DROP_SESSION); return; }
    handle_session_datagram(rig, type, b, now_ns);
}

/* ---- time ---- */

/* One period of rig-clocked mode (section 5): take the command, the miss rule, STATE. */
static void period(struct rig *rig, uint64_t now_ns)
{
    int clipped = 0;
    char line[128];

    if (rig->state != RIG_ACTIVE) {
        /* IDLE and LATCHED: the safe state, a STATE every period so the rig can be watched. */
        safe_state(rig);
        rig->has_kept = 0;
        send_state(rig, now_ns, 0);
        return;
    }
    if (!rig->sent_in_run) {
        /* The period before STATE 0 has no STATE of this run to answer: not a miss. */
        send_state(rig, now_ns, 0);
        return;
    }
    if (rig->has_kept) {
        rig->misses_in_row = 0;
        clipped = apply(rig, rig->kept_mode, rig->kept_force);
        rig->echo_stamp = rig->kept_stamp;
        rig->echo_arrival_ns = rig->kept_arrival_ns;
        rig->answered = rig->last_sent_seq;
        rig->counters.commands_applied++;
    } else {
        /* A miss: the last force (and mode) is applied again, as FCI does. */
        if (rig->misses_in_row < UINT16_MAX) rig->misses_in_row++;
        if (rig->missed_total < UINT32_MAX) rig->missed_total++;
        rig->counters.misses_lifetime++;
    }
    rig->has_kept = 0;
    plant_step(rig);
    if (rig->misses_in_row >= rig->n_missed) {
        latch(rig, LATCH_MISSED);
        sprintf(line, "latched reason=missed_commands after_periods=%u sequence=%lu",
                (unsigned)rig->misses_in_row, (unsigned long)rig->next_seq);
        event(rig, line);
    }
    send_state(rig, now_ns, clipped);
}

uint64_t rig_tick(struct rig *rig, uint64_t now_ns)
{
    const uint64_t second = 1000000000u;
    uint64_t next;

    if (rig->has_session && (rig->state == RIG_IDLE || rig->state == RIG_LATCHED) &&
        now_ns - rig->last_heard_ns >= second)
        close_session(rig, "timeout");
    if (rig->has_session && rig->mode == RIG_MODE_LOCKSTEP && rig->state == RIG_ACTIVE &&
        now_ns - rig->last_command_ns >= 2 * second) {
        latch(rig, LATCH_MISSED);
        event(rig, "latched reason=liveness after_periods=0");
        send_state(rig, now_ns, 0);
    }
    if (!rig->has_session) return now_ns + second / 20;
    if (rig->mode == RIG_MODE_LOCKSTEP) return now_ns + second / 100;

    if (now_ns >= rig->next_tick_ns + rig->period_ns) {
        /* Woke a whole period late or more: those periods are gone; run one now and take
         * the clock from here rather than send a burst of STATEs. */
        rig->counters.overruns += (now_ns - rig->next_tick_ns) / rig->period_ns;
        rig->next_tick_ns = now_ns;
    }
    while (now_ns >= rig->next_tick_ns) {
        period(rig, now_ns);
        rig->next_tick_ns += rig->period_ns;
    }
    next = rig->next_tick_ns;
    return next;
}

void rig_init(struct rig *rig, const struct rig_config *cfg, const struct rig_ops *ops)
{
    memset(rig, 0, sizeof *rig);
    rig->cfg = *cfg;
    rig->ops = *ops;
    rig->state = RIG_UNCONNECTED;
    rig->answered = NO_SEQUENCE;
    rig->holding = 1;
    if (!crc_ready) crc_init();
}
