/* Runs an AVR program (avr_main.c) in libsimavr (ATmega328P, 16 MHz) until it sleeps with
 * interrupts off, then prints the COUNT bytes of data memory at ADDR (from avr-nm) in hex and the
 * cycles run: usage: filter-cycles FIRMWARE.elf ADDR COUNT */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sim_avr.h>
#include <sim_elf.h>

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    (void)how_long;
}

int main(int argc, char **argv)
{
    elf_firmware_t fw;
    avr_t *avr;
    unsigned long addr, count, k;
    int state = cpu_Running;
    if (argc != 4) {
        fprintf(stderr, "usage: filter-cycles FIRMWARE.elf DATA_ADDRESS COUNT\n");
        return 2;
    }
    addr = strtoul(argv[2], NULL, 0) & 0xFFFFu;
    count = strtoul(argv[3], NULL, 0);
    if (addr + count > 0x900u) {
        fprintf(stderr, "filter-cycles: %lu bytes at 0x%lx are outside the data memory\n", count, addr);
        return 2;
    }
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "filter-cycles: cannot read %s\n", argv[1]);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        return 1;
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000u;
    avr->sleep = no_sleep;
    avr->log = LOG_ERROR;
    while (state != cpu_Done && state != cpu_Crashed && avr->cycle < 2000000000ull)
        state = avr_run(avr);
    if (state != cpu_Done) {
        fprintf(stderr, "filter-cycles: program did not finish (state %d)\n", state);
        return 1;
    }
    for (k = 0; k < count; k++)
        printf("%02x", avr->data[addr + k]);
    printf("\ncycles %llu\n", (unsigned long long)avr->cycle);
    return 0;
}
