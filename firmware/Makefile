# The IXI-Play firmware: the portable core (core/), its host build (host/), the emulated
# Cortex-M3 (m3/, QEMU's lm3s6965evb) and the MBED LPC1768 (lpc1768/).
#
#   make -C firmware            # build/libixi_firmware.so and build/libixi_firmware_asan.so
#   make -C firmware check      # the core with the strict flags, gcc and (if present) clang
#   make -C firmware coefficients   # regenerate core/coefficients.h from engine.control
#   make -C firmware m3         # build/ixi_m3.elf (arm-none-eabi-gcc)
#   make -C firmware qemu       # the conformance vectors replayed in qemu-system-arm
#   make -C firmware budget     # the 2 ms budget measured in QEMU (tools/measure_budget.py)
#   make -C firmware lpc1768    # build/ixi_lpc1768.elf and .bin (for the MBED), and its sizes
#   make -C firmware vectors    # regenerate vectors/*.ixv from the Python reference
#
# tests/firmware reads CORE_SOURCES, HOST_SOURCES, STRICT, HOST_FLAGS, ASAN_FLAGS, ARM_FLAGS,
# ARM_LIBS, M3_SOURCES, M3_LDSCRIPT, LPC_SOURCES and LPC_LDSCRIPT from this file (one definition
# of each, on one line), so the tests build what this builds.

ifeq ($(origin CC),default)
CC := gcc
endif
CLANG ?= /usr/bin/clang
PYTHON ?= ../.venv/bin/python
BUILD ?= build

CORE_SOURCES := core/memory_uart.c core/frame.c core/messages.c core/queue.c core/design.c core/fixed.c core/estimator_fit.c core/estimator.c core/control.c core/feedforward.c core/identify.c core/firmware.c core/tick.c core/service.c
HOST_SOURCES := host/ixi_host.c
HEADERS := $(wildcard core/*.h host/*.h)

# The issue's flags, and what a firmware engineer adds: no implicit double, no silent
# narrowing, prototypes for everything.
STRICT := -std=c99 -Wall -Wextra -pedantic -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wdouble-promotion -Wconversion -Wundef -Wcast-qual -Wcast-align
# The host's queue takes the largest capacity INFO can announce (65535), as the twin allows.
HOST_FLAGS := -O2 -fPIC -shared -fvisibility=hidden -DIXI_QUEUE_MAX=65535
ASAN_FLAGS := -O1 -g -fPIC -shared -fvisibility=hidden -DIXI_QUEUE_MAX=65535 -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

# The Cortex-M3 builds (Debian's gcc-arm-none-eabi, newlib for memcpy and memset; no heap:
# nothing defines _sbrk). -O3 -flto -funroll-loops: flash is plentiful (64 KB allowed) and time
# is not: the worst sample takes 3.5 % fewer instructions than at -O3 alone, 10 % fewer than at
# -O2 (docs/firmware.md, "The 2 ms budget"). Soft float (no FPU), libgcc's, for the little float
# left outside the loops.
ARM_CC ?= arm-none-eabi-gcc
ARM_OBJCOPY ?= arm-none-eabi-objcopy
ARM_SIZE ?= arm-none-eabi-size
QEMU ?= qemu-system-arm
PYTHON3 ?= python3
ARM_FLAGS := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft -O3 -flto -funroll-loops -g -ffunction-sections -fdata-sections -nostartfiles -Wl,--gc-sections
ARM_LIBS := -lm
M3_SOURCES := m3/startup.c m3/semihost.c m3/replay.c m3/bench.c m3/main.c
M3_LDSCRIPT := m3/lm3s6965.ld
LPC_SOURCES := lpc1768/startup.c lpc1768/board.c lpc1768/main.c
LPC_LDSCRIPT := lpc1768/lpc1768.ld
M3_HEADERS := $(wildcard m3/*.h)
LPC_HEADERS := $(wildcard lpc1768/*.h)
VECTOR_FILES := $(wildcard vectors/*.ixv)

.PHONY: all host asan check coefficients clean m3 qemu budget lpc1768 size vectors

all: host asan

host: $(BUILD)/libixi_firmware.so
asan: $(BUILD)/libixi_firmware_asan.so

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/libixi_firmware.so: $(CORE_SOURCES) $(HOST_SOURCES) $(HEADERS) | $(BUILD)
	$(CC) $(STRICT) $(HOST_FLAGS) -o $@ $(CORE_SOURCES) $(HOST_SOURCES) -lm

$(BUILD)/libixi_firmware_asan.so: $(CORE_SOURCES) $(HOST_SOURCES) $(HEADERS) | $(BUILD)
	$(CC) $(STRICT) $(ASAN_FLAGS) -o $@ $(CORE_SOURCES) $(HOST_SOURCES) -lm

# The core alone, as a board would compile it (the robot's queue size), with each compiler.
check: | $(BUILD)
	for f in $(CORE_SOURCES) $(HOST_SOURCES); do $(CC) $(STRICT) -O2 -c $$f -o $(BUILD)/check.o || exit 1; done
	@echo "$(CC): clean"
	@if [ -x $(CLANG) ]; then for f in $(CORE_SOURCES) $(HOST_SOURCES); do $(CLANG) $(STRICT) -O2 -c $$f -o $(BUILD)/check.o || exit 1; done; echo "clang: clean"; else echo "clang: not installed ($(CLANG)), skipped"; fi

coefficients:
	$(PYTHON) tools/gen_coefficients.py

m3: $(BUILD)/ixi_m3.elf

$(BUILD)/ixi_m3.elf: $(CORE_SOURCES) $(M3_SOURCES) $(HEADERS) $(M3_HEADERS) $(M3_LDSCRIPT) | $(BUILD)
	$(ARM_CC) $(STRICT) $(ARM_FLAGS) -T $(M3_LDSCRIPT) -Wl,-Map=$(BUILD)/ixi_m3.map -o $@ $(CORE_SOURCES) $(M3_SOURCES) $(ARM_LIBS)

# Every vector replayed on the emulated Cortex-M3; the results next to the image.
qemu: $(BUILD)/ixi_m3.elf
	$(QEMU) -M lm3s6965evb -nographic -monitor none -serial none -semihosting-config "enable=on,target=native,arg=replay$$(for v in $(VECTOR_FILES); do printf ',arg=%s,arg=%s' $$v $(BUILD)/$$(basename $$v .ixv).out; done)" -kernel $<

budget: $(BUILD)/ixi_m3.elf
	$(PYTHON) tools/measure_budget.py --elf $<

lpc1768: $(BUILD)/ixi_lpc1768.bin size

$(BUILD)/ixi_lpc1768.elf: $(CORE_SOURCES) $(LPC_SOURCES) $(HEADERS) $(LPC_HEADERS) $(LPC_LDSCRIPT) | $(BUILD)
	$(ARM_CC) $(STRICT) $(ARM_FLAGS) -T $(LPC_LDSCRIPT) -Wl,-Map=$(BUILD)/ixi_lpc1768.map -o $@ $(CORE_SOURCES) $(LPC_SOURCES) $(ARM_LIBS)

# The MBED takes the raw image by drag and drop; its vector table's checksum written here.
$(BUILD)/ixi_lpc1768.bin: $(BUILD)/ixi_lpc1768.elf
	$(ARM_OBJCOPY) -O binary $< $@
	$(PYTHON3) lpc1768/checksum.py $@

# Flash = text + data, RAM = data + bss (the stack included); the limits are 64 KB and 16 KB.
size: $(BUILD)/ixi_lpc1768.elf
	$(ARM_SIZE) $<
	@$(ARM_SIZE) $< | awk 'NR == 2 { printf "LPC1768: flash %d bytes (limit 65536), RAM %d bytes (limit 16384)\n", $$1 + $$2, $$2 + $$3 }'

vectors:
	$(PYTHON) tools/gen_vectors.py

clean:
	rm -rf $(BUILD)
