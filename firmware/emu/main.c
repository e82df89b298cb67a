/* tilt-emu: the emulated Droplet Rig board. Runs the firmware .elf on libsimavr (ATmega328P at
 * 16 MHz) with a virtual MPU-6050 that follows a trajectory table, and bridges the UART to a pty.
 * Prints the pty path on stdout, waits for the host's first byte, runs until the host closes.
 * SIGTERM and SIGINT end it as the host closing does (EEPROM saved, --link removed), at once. */
#define _GNU_SOURCE
#include <errno.h>
#include <getopt.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <avr_eeprom.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_io.h>

#include "mpu_model.h"
#include "pty_bridge.h"

#define CPU_HZ 16000000u
#define TWCR_ADDR 0xBCu
#define STEPS_PER_PUMP 4000
#define EEPROM_SIZE 1024u

static void usage(FILE *out)
{
    fprintf(out,
            "usage: tilt-emu --firmware tilt.elf --table truth.bin [options]\n"
            "  --speed X              emulated/real time (default 1; 0 = as fast as possible)\n"
            "  --seed N               noise seed (default 0)\n"
            "  --who-am-i 0xNN        WHO_AM_I of the virtual sensor (default 0x68)\n"
            "  --unplug A:B           sensor off the bus from A to B seconds (repeatable)\n"
            "  --accel-noise-mg V     --gyro-noise-dps V   RMS per axis\n"
            "  --accel-bias-mg X,Y,Z  --gyro-bias-dps X,Y,Z\n"
            "  --accel-scale-error X,Y,Z  --gyro-scale-error X,Y,Z   fractions\n"
            "  --link PATH            also make PATH a symlink to the pty\n"
            "  --stop-after T         exit after T seconds of emulated time\n"
            "  --eeprom FILE          EEPROM contents: loaded at start if FILE exists, saved at exit\n"
            "  --verbose              print emulated time, wall time and byte counts at the end\n");
}

static int parse_triple(const char *s, double out[3], double unit)
{
    char *end;
    int i;
    for (i = 0; i < 3; i++) {
        out[i] = strtod(s, &end) * unit;
        if (end == s || (i < 2 && *end != ',') || (i == 2 && *end != '\0'))
            return -1;
        s = end + 1;
    }
    return 0;
}

static double parse_number(const char *opt, const char *s)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end != '\0') {
        fprintf(stderr, "tilt-emu: %s: not a number: %s\n", opt, s);
        exit(2);
    }
    return v;
}

/* simavr 1.6 keeps TWINT set when the firmware writes 1 to it (the datasheet says that clears
 * it), so a polled TWI driver would not wait. Chained after simavr's own TWCR handler. */
static void twcr_write_fix(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    if (v & 0x80u)
        avr->data[addr] &= (uint8_t)~0x80u;
}

static avr_cycle_count_t cycles_asleep;

/* Sleep instructions cost no wall time: pacing (if any) is done by the main loop. */
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    cycles_asleep += how_long;
}

/* simavr's messages go to stderr (stdout carries the pty path only); warnings and worse. */
static void stderr_logger(avr_t *avr, const int level, const char *format, va_list ap)
{
    (void)avr;
    if (level <= LOG_WARNING)
        vfprintf(stderr, format, ap);
}

/* A board's EEPROM outlives its power: keep it in a file between runs (absent file: erased). */
static int load_eeprom(avr_t *avr, const char *path)
{
    static uint8_t image[EEPROM_SIZE];
    avr_eeprom_desc_t d = {image, 0, EEPROM_SIZE};
    FILE *f = fopen(path, "rb");
    if (!f)
        return errno == ENOENT ? 0 : (perror(path), -1);
    if (fread(image, 1, EEPROM_SIZE, f) != EEPROM_SIZE) {
        fprintf(stderr, "tilt-emu: %s: byte 0: expected %u bytes of EEPROM\n", path, EEPROM_SIZE);
        fclose(f);
        return -1;
    }
    fclose(f);
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &d);
    return 0;
}

static int save_eeprom(avr_t *avr, const char *path)
{
    avr_eeprom_desc_t d = {NULL, 0, EEPROM_SIZE};
    FILE *f;
    avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &d);
    f = fopen(path, "wb");
    if (!f || !d.ee || fwrite(d.ee, 1, EEPROM_SIZE, f) != EEPROM_SIZE) {
        perror(path);
        if (f)
            fclose(f);
        return -1;
    }
    fclose(f);
    return 0;
}

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void on_stop_signal(int sig)
{
    (void)sig;
    bridge_stop_requested = 1;
}

static void catch_stop_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop_signal; /* no SA_RESTART: a blocking poll returns EINTR */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}

int main(int argc, char **argv)
{
    static const struct option opts[] = {
        {"firmware", required_argument, 0, 'f'}, {"table", required_argument, 0, 't'},
        {"speed", required_argument, 0, 's'},    {"seed", required_argument, 0, 'S'},
        {"who-am-i", required_argument, 0, 'w'}, {"unplug", required_argument, 0, 'u'},
        {"accel-noise-mg", required_argument, 0, 'a'}, {"gyro-noise-dps", required_argument, 0, 'g'},
        {"accel-bias-mg", required_argument, 0, 'A'}, {"gyro-bias-dps", required_argument, 0, 'G'},
        {"accel-scale-error", required_argument, 0, 'x'},
        {"gyro-scale-error", required_argument, 0, 'y'}, {"link", required_argument, 0, 'l'},
        {"stop-after", required_argument, 0, 'T'}, {"verbose", no_argument, 0, 'v'},
        {"eeprom", required_argument, 0, 'e'},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    static mpu_model mpu;
    static pty_bridge bridge;
    const char *firmware = NULL, *table = NULL, *link = NULL, *eeprom = NULL;
    double speed = 1.0, stop_after = -1, start_wall;
    elf_firmware_t fw;
    avr_t *avr;
    int c, verbose = 0;

    memset(&mpu, 0, sizeof mpu);
    mpu.who_am_i = 0x68;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'f': firmware = optarg; break;
        case 't': table = optarg; break;
        case 's': speed = parse_number("--speed", optarg); break;
        case 'S': mpu.err.seed = strtoull(optarg, NULL, 0); break;
        case 'w': mpu.who_am_i = (uint8_t)strtoul(optarg, NULL, 0); break;
        case 'u': {
            double a, b;
            char tail;
            if (mpu.n_unplugs >= MPU_MAX_UNPLUGS || sscanf(optarg, "%lf:%lf%c", &a, &b, &tail) != 2
                || !(b > a)) {
                fprintf(stderr, "tilt-emu: --unplug wants A:B with B > A (at most %d): %s\n",
                        MPU_MAX_UNPLUGS, optarg);
                return 2;
            }
            mpu.unplug_from[mpu.n_unplugs] = a;
            mpu.unplug_to[mpu.n_unplugs++] = b;
            break;
        }
        case 'a': mpu.err.accel_noise_g = parse_number("--accel-noise-mg", optarg) * 1e-3; break;
        case 'g': mpu.err.gyro_noise_dps = parse_number("--gyro-noise-dps", optarg); break;
        case 'A': case 'G': case 'x': case 'y': {
            double *dst = c == 'A' ? mpu.err.accel_bias_g : c == 'G' ? mpu.err.gyro_bias_dps
                        : c == 'x' ? mpu.err.accel_scale : mpu.err.gyro_scale;
            const char *name = c == 'A' ? "--accel-bias-mg" : c == 'G' ? "--gyro-bias-dps"
                             : c == 'x' ? "--accel-scale-error" : "--gyro-scale-error";
            if (parse_triple(optarg, dst, c == 'A' ? 1e-3 : 1.0) != 0) {
                fprintf(stderr, "tilt-emu: %s wants X,Y,Z: %s\n", name, optarg);
                return 2;
            }
            break;
        }
        case 'l': link = optarg; break;
        case 'T': stop_after = parse_number("--stop-after", optarg); break;
        case 'v': verbose = 1; break;
        case 'e': eeprom = optarg; break;
        case 'h': usage(stdout); return 0;
        default: usage(stderr); return 2;
        }
    }
    if (!firmware || !table || speed < 0) {
        usage(stderr);
        return 2;
    }
    if (mpu_table_load(&mpu.table, table) != 0)
        return 2;

    avr_global_logger_set(stderr_logger);
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(firmware, &fw) != 0) {
        fprintf(stderr, "tilt-emu: %s: cannot read the firmware\n", firmware);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "tilt-emu: libsimavr lacks the atmega328p\n");
        return 1;
    }
    avr_init(avr);
    fw.frequency = CPU_HZ;
    avr_load_firmware(avr, &fw);
    avr->frequency = CPU_HZ;
    avr->sleep = no_sleep;
    avr->log = LOG_WARNING;
    avr_register_io_write(avr, TWCR_ADDR, twcr_write_fix, NULL);
    if (eeprom && load_eeprom(avr, eeprom) != 0)
        return 2;

    mpu_model_attach(&mpu, avr);
    if (bridge_open(&bridge, avr) != 0)
        return 1;
    catch_stop_signals();
    if (link) {
        unlink(link);
        if (symlink(bridge.path, link) != 0) {
            perror(link);
            return 1;
        }
    }
    printf("%s\n", bridge.path);
    fflush(stdout);

    if (bridge_wait_for_host(&bridge) != 0) {
        if (link)
            unlink(link);
        return 0;
    }
    start_wall = wall_s();
    while (!bridge_stop_requested) {
        int i, state = cpu_Running;
        for (i = 0; i < STEPS_PER_PUMP && bridge_pending(&bridge) < BRIDGE_HIGH_WATER; i++) {
            state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed)
                break;
        }
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "tilt-emu: the firmware stopped (%s) at %.6f s\n",
                    state == cpu_Crashed ? "crashed" : "done", (double)avr->cycle / CPU_HZ);
            bridge_pump(&bridge);
            break;
        }
        bridge_pump(&bridge);
        if (bridge.host_gone)
            break;
        {
            double emu_t = (double)avr->cycle / CPU_HZ;
            if (stop_after >= 0 && emu_t >= stop_after)
                break;
            if (bridge_pending(&bridge) >= BRIDGE_HIGH_WATER) {
                bridge_wait(&bridge, 100); /* backpressure: the CPU waits for the host */
            } else if (speed > 0) {
                double ahead = emu_t / speed - (wall_s() - start_wall);
                if (ahead > 0.002)
                    bridge_wait(&bridge, (int)(ahead * 1000));
            }
        }
    }
    if (eeprom && save_eeprom(avr, eeprom) != 0)
        return 1;
    if (verbose)
        fprintf(stderr, "tilt-emu: emulated %.6f s in %.3f s wall, CPU awake %.1f %%; "
                "%llu bytes to the host, %llu from it\n",
                (double)avr->cycle / CPU_HZ, wall_s() - start_wall,
                100.0 * (1.0 - (double)cycles_asleep / (double)(avr->cycle ? avr->cycle : 1)),
                (unsigned long long)bridge.bytes_out, (unsigned long long)bridge.bytes_in);
    if (link)
        unlink(link);
    return 0;
}
