/*
 * insn_count: a QEMU TCG plugin (API version 1, QEMU 7.2) that counts the guest
 * instructions executed between marker stores, for gyrowarp's on-target benchmarks.
 *
 * Markers: the firmware owns a 256-byte array MARKS (its address is the plugin
 * argument `marks=0x...`, read from the ELF by firmware/bench.sh). A byte store to
 * MARKS[2r] opens region r (0 <= r < 128), a store to MARKS[2r + 1] closes it. Per
 * region the plugin sums the instructions executed from the opening store (exclusive)
 * to the closing store (inclusive), and keeps the number of closes and the smallest
 * and largest single count. Regions may nest; each is counted on its own. The
 * constant cost of the marker code itself is what an empty region measures (the
 * firmware measures one, region 0), and bench.sh subtracts it.
 *
 * With `pcs=1` it also counts, per innermost open region, how often each guest PC
 * executed; bench.sh maps those PCs to functions with the ELF's symbol table.
 *
 * Output (`out=FILE`, default stderr), one line per region that was closed at least once:
 *   region <r> <closes> <sum> <min> <max>
 * and with pcs=1 lines  pc <r> <hex pc> <count>.
 *
 * Build: gcc -O2 -shared -fPIC -o insn_count.so insn_count.c
 * Run:   qemu-system-arm ... -plugin ./insn_count.so,marks=0x20000000,out=counts.txt
 *
 * SPDX-License-Identifier: GPL-2.0-or-later (it includes qemu-plugin-v1.h, restated
 * from QEMU's GPL-2.0-or-later API header).
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qemu-plugin-v1.h"

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

#define REGIONS 128
#define STACK 16
#define PC_SLOTS (1u << 18)

struct region {
    uint64_t closes, sum, min, max, open_at;
    int open;
};

static struct region regions[REGIONS];
static uint64_t total;          /* instructions executed so far */
static uint64_t marks_base;     /* address of MARKS */
static int stack[STACK];        /* open regions, innermost last */
static int depth;
static int want_pcs;
static const char *out_path;

/* Open-addressing table of (region, pc) -> count. */
struct pc_slot {
    uint64_t key; /* (region + 1) << 32 | pc; 0 = empty */
    uint64_t count;
};
static struct pc_slot *pcs;
static uint64_t pc_overflow;

static void count_pc(int r, uint64_t pc)
{
    uint64_t key = ((uint64_t)(r + 1) << 32) | (pc & 0xffffffffu);
    uint64_t h = (key * 0x9e3779b97f4a7c15ull) >> 46; /* 18 bits */
    for (unsigned probe = 0; probe < 64; probe++) {
        struct pc_slot *s = &pcs[(h + probe) & (PC_SLOTS - 1)];
        if (s->key == key) {
            s->count++;
            return;
        }
        if (s->key == 0) {
            s->key = key;
            s->count = 1;
            return;
        }
    }
    pc_overflow++;
}

static void on_insn(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    total++;
    if (want_pcs && depth > 0) {
        count_pc(stack[depth - 1], (uint64_t)(uintptr_t)udata);
    }
}

static void on_store(unsigned int vcpu, qemu_plugin_meminfo_t info, uint64_t vaddr,
                     void *udata)
{
    (void)vcpu;
    (void)udata;
    /* Markers are byte stores. The start-up code zeroes MARKS with word stores, which
     * would otherwise "open" every even region at once and leave them on the stack
     * (their PCs charged to the last of them until it first closes). */
    if (vaddr < marks_base || vaddr >= marks_base + 2 * REGIONS ||
        qemu_plugin_mem_size_shift(info) != 0) {
        return;
    }
    unsigned off = (unsigned)(vaddr - marks_base);
    int r = (int)(off / 2);
    struct region *g = &regions[r];
    if ((off & 1) == 0) {
        g->open = 1;
        g->open_at = total;
        if (depth < STACK) {
            stack[depth++] = r;
        }
        return;
    }
    if (!g->open) {
        return; /* a close without an open: ignored */
    }
    uint64_t n = total - g->open_at;
    g->open = 0;
    g->sum += n;
    if (g->closes == 0 || n < g->min) {
        g->min = n;
    }
    if (n > g->max) {
        g->max = n;
    }
    g->closes++;
    /* Pop r (normally the innermost). */
    for (int i = depth - 1; i >= 0; i--) {
        if (stack[i] == r) {
            memmove(&stack[i], &stack[i + 1], (size_t)(depth - 1 - i) * sizeof stack[0]);
            depth--;
            break;
        }
    }
}

static void on_tb(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t pc = qemu_plugin_insn_vaddr(insn);
        qemu_plugin_register_vcpu_insn_exec_cb(insn, on_insn, QEMU_PLUGIN_CB_NO_REGS,
                                               (void *)(uintptr_t)pc);
        qemu_plugin_register_vcpu_mem_cb(insn, on_store, QEMU_PLUGIN_CB_NO_REGS,
                                         QEMU_PLUGIN_MEM_W, NULL);
    }
}

static void at_exit(qemu_plugin_id_t id, void *udata)
{
    (void)id;
    (void)udata;
    FILE *f = stderr;
    if (out_path != NULL) {
        f = fopen(out_path, "w");
        if (f == NULL) {
            perror(out_path);
            f = stderr;
        }
    }
    fprintf(f, "total %" PRIu64 "\n", total);
    for (int r = 0; r < REGIONS; r++) {
        struct region *g = &regions[r];
        if (g->closes > 0) {
            fprintf(f, "region %d %" PRIu64 " %" PRIu64 " %" PRIu64 " %" PRIu64 "\n", r,
                    g->closes, g->sum, g->min, g->max);
        }
    }
    if (want_pcs) {
        for (uint32_t i = 0; i < PC_SLOTS; i++) {
            if (pcs[i].key != 0) {
                fprintf(f, "pc %d 0x%08" PRIx64 " %" PRIu64 "\n",
                        (int)(pcs[i].key >> 32) - 1, pcs[i].key & 0xffffffffu,
                        pcs[i].count);
            }
        }
        if (pc_overflow > 0) {
            fprintf(f, "pc_overflow %" PRIu64 "\n", pc_overflow);
        }
    }
    if (f != stderr) {
        fclose(f);
    }
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "marks=", 6) == 0) {
            marks_base = strtoull(a + 6, NULL, 0);
        } else if (strncmp(a, "out=", 4) == 0) {
            out_path = a + 4;
        } else if (strcmp(a, "pcs=1") == 0) {
            want_pcs = 1;
        } else {
            fprintf(stderr, "insn_count: unknown argument %s\n", a);
            return -1;
        }
    }
    if (marks_base == 0) {
        fprintf(stderr, "insn_count: needs marks=<address of MARKS>\n");
        return -1;
    }
    if (want_pcs) {
        pcs = calloc(PC_SLOTS, sizeof *pcs);
        if (pcs == NULL) {
            return -1;
        }
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb);
    qemu_plugin_register_atexit_cb(id, at_exit, NULL);
    return 0;
}
