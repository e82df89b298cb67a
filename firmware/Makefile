# Droplet Rig firmware: ATmega328P (Arduino Uno/Nano) + MPU-6050, its emulated board, and the
# host build of the portable core.
#   make all                      tilt.elf, tilt.hex (with flash/RAM use), tilt-emu, libtiltcore.so
#   make flash PORT=/dev/ttyUSB0  [BAUD=57600 for the old Nano bootloader]
#   make UART_BAUD=250000 all     another UART speed (115200 default; 250000, 500000, 1000000)
#   make BOARD_NAME=nano all      the name in HELLO (default uno; at most 24 ASCII characters)
#   make BUILD=/some/dir ...      build elsewhere (e.g. a second UART speed beside the default)
#   make SAMPLE_MAX_HZ_CPU=N all  SAMPLE frames/s the CPU sends at most (default 800; more than the
#                                 CPU can serve at a 1000 Hz tick, for the tests of missed ticks)
MCU        ?= atmega328p
F_CPU      ?= 16000000UL
UART_BAUD  ?= 115200
BOARD_NAME ?= uno
SAMPLE_MAX_HZ_CPU ?= 800
PORT       ?= /dev/ttyUSB0
BAUD       ?= 115200
FLASH_MAX  := 30720
RAM_MAX    := 1536

BUILD ?= build
CORE_SRC := $(sort $(wildcard core/*.c))
AVR_SRC  := $(sort $(wildcard avr/*.c))
EMU_SRC  := $(sort $(wildcard emu/*.c))
CORE_HDR := $(wildcard core/*.h)

AVR_CC     := avr-gcc
AVR_CFLAGS := -std=gnu99 -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DTILT_UART_BAUD=$(UART_BAUD)UL \
              -DTILT_BOARD_NAME='"$(BOARD_NAME)"' -DTILT_SAMPLE_MAX_HZ_CPU=$(SAMPLE_MAX_HZ_CPU)u -Os \
              -Wall -Wextra -Werror -ffunction-sections -fdata-sections -flto -Icore -MMD -MP
AVR_LDFLAGS := -mmcu=$(MCU) -Os -flto -Wl,--gc-sections

HOST_CC     := gcc
HOST_CFLAGS := -std=c99 -O2 -fPIC -Wall -Wextra -Werror -MMD -MP
EMU_CFLAGS  := -std=gnu99 -O2 -Wall -Wextra -Werror -I/usr/include/simavr -MMD -MP
EMU_LIBS    := -lsimavr -lutil -lm

AVR_OBJ  := $(patsubst %.c,$(BUILD)/avr-obj/%.o,$(CORE_SRC) $(AVR_SRC))
HOST_OBJ := $(patsubst %.c,$(BUILD)/host-obj/%.o,$(CORE_SRC))
EMU_OBJ  := $(patsubst %.c,$(BUILD)/emu-obj/%.o,$(EMU_SRC))
# The UART speed, the board name and the CPU's SAMPLE limit are baked into the firmware: rebuild when they (or this
# Makefile) change.
BAUD_STAMP := $(BUILD)/config-$(UART_BAUD)-$(BOARD_NAME)-$(SAMPLE_MAX_HZ_CPU)

.PHONY: all firmware emu host flash size clean
all: firmware emu host
firmware: $(BUILD)/tilt.hex size
emu: $(BUILD)/tilt-emu
host: $(BUILD)/host/libtiltcore.so

$(BAUD_STAMP): Makefile
	@mkdir -p $(BUILD)
	@rm -f $(BUILD)/config-* $(BUILD)/uart-baud-*
	@touch $@

$(BUILD)/avr-obj/%.o: %.c $(BAUD_STAMP)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CFLAGS) -c $< -o $@

$(BUILD)/tilt.elf: $(AVR_OBJ)
	$(AVR_CC) $(AVR_LDFLAGS) $^ -o $@

$(BUILD)/tilt.hex: $(BUILD)/tilt.elf
	avr-objcopy -O ihex -R .eeprom $< $@

# Prints flash and RAM use and fails when the firmware no longer fits beside the bootloader.
size: $(BUILD)/tilt.elf
	@set -e; set -- $$(avr-size -A $< | awk '/^\.text|^\.data|^\.bss/ {s[$$1]=$$2} \
	    END {print s[".text"]+s[".data"], s[".data"]+s[".bss"]}'); \
	echo "tilt.elf: flash $$1 B of $(FLASH_MAX) B, RAM (static) $$2 B of $(RAM_MAX) B"; \
	test $$1 -le $(FLASH_MAX) || { echo "flash use over $(FLASH_MAX) B" >&2; exit 1; }; \
	test $$2 -le $(RAM_MAX) || { echo "RAM use over $(RAM_MAX) B" >&2; exit 1; }

$(BUILD)/host-obj/%.o: %.c Makefile
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/host/libtiltcore.so: $(HOST_OBJ)
	@mkdir -p $(dir $@)
	$(HOST_CC) -shared $^ -o $@

$(BUILD)/emu-obj/%.o: %.c Makefile
	@mkdir -p $(dir $@)
	$(HOST_CC) $(EMU_CFLAGS) -c $< -o $@

$(BUILD)/tilt-emu: $(EMU_OBJ)
	$(HOST_CC) $^ -o $@ $(EMU_LIBS)

flash: $(BUILD)/tilt.hex
	avrdude -p m328p -c arduino -P $(PORT) -b $(BAUD) -D -U flash:w:$<:i

clean:
	rm -rf $(BUILD)

-include $(AVR_OBJ:.o=.d) $(HOST_OBJ:.o=.d) $(EMU_OBJ:.o=.d)
