# artmouth firmware: the 25 kHz controller (law + safety + protocol) for Cortex-M7 and the host.
#   make pil          ELF for QEMU mps2-an500 over UART0          -> build/pil/artmouth-pil.elf
#   make pil-sh       ELF for QEMU mps2-an500 over semihosting    -> build/pil-sh/artmouth-pil-sh.elf
#   make pil-poll     the UART ELF busy-polling instead of WFI + RX interrupt (comparison only)
#   make nucleo-h743  ELF for a Nucleo-H743ZI (compiled, not run) -> build/nucleo/artmouth-nucleo-h743.elf
#   make host-lib     the same sources as build/host/libartmouth_fw.so (ctypes)
#   make host-tests   build and run the C tests on the host (codec vectors)
#   make fuzz         the protocol engine under ASan + UBSan, random and mutated frames
#   make plugin       QEMU TCG plugin counting instructions -> build/host/libinsn_count.so
# Artifacts are written to a temporary name and renamed: a process that has the old .so mapped or
# is loading the old ELF in QEMU keeps a whole file while another test process rebuilds.
# Bit-exactness with the numba reference needs -ffp-contract=off (no fused multiply-add) and no fast-math.

CROSS ?= arm-none-eabi-
HOSTCC ?= gcc
B := build
CORE := src/law.c src/safety.c src/governor.c src/control.c src/protocol.c src/app.c
HDRS := $(wildcard src/*.h hal/*.h)
VECTORS ?= ../tests/firmware/vectors/wire_vectors.txt

# build id: sha256 over the sorted sources (path, NUL, content): artmouth.firmware.build computes the same
ID_FILES := $(sort $(wildcard src/*.c src/*.h hal/*.c hal/*.h hal/*.ld) Makefile)
BUILD_ID := $(shell for f in $(ID_FILES); do printf '%s\000' "$$f"; cat "$$f"; done | sha256sum | cut -c1-16)

# a stamp that changes with the id: every object depends on it, so no artifact keeps a stale id
ID_STAMP := $(B)/build_id
$(shell mkdir -p $(B) && (echo '$(BUILD_ID)' | cmp -s - $(ID_STAMP) || echo '$(BUILD_ID)' > $(ID_STAMP)))

WARN := -std=c11 -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Wno-unused-parameter
MATH := -ffp-contract=off -fno-fast-math
EXTRA_CFLAGS ?=
COMMON := $(WARN) $(MATH) -O2 -ffreestanding -DAM_BUILD_ID='"$(BUILD_ID)"' $(EXTRA_CFLAGS)
M7 := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard -ffunction-sections -fdata-sections
M7LD := -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections

.PHONY: all pil pil-sh pil-poll nucleo-h743 host-lib host-tests codec-test fuzz plugin build-id clean
all: host-lib pil nucleo-h743

build-id:
	@echo $(BUILD_ID)

# ---- QEMU mps2-an500 ----
PIL_OBJ := $(patsubst src/%.c,$(B)/pil/%.o,$(CORE)) $(B)/pil/pil_mps2.o
pil: $(B)/pil/artmouth-pil.elf
$(B)/pil/%.o: src/%.c $(HDRS) Makefile $(ID_STAMP) | $(B)/pil
	$(CROSS)gcc $(COMMON) $(M7) -c $< -o $@
$(B)/pil/pil_mps2.o: hal/pil_mps2.c $(HDRS) Makefile $(ID_STAMP) | $(B)/pil
	$(CROSS)gcc $(COMMON) $(M7) -c $< -o $@
$(B)/pil/artmouth-pil.elf: $(PIL_OBJ) hal/mps2_an500.ld
	$(CROSS)gcc $(M7) $(M7LD) -T hal/mps2_an500.ld $(PIL_OBJ) -lm -o $@.tmp -Wl,-Map,$(B)/pil/artmouth-pil.map
	mv -f $@.tmp $@

PILSH_OBJ := $(patsubst src/%.c,$(B)/pil-sh/%.o,$(CORE)) $(B)/pil-sh/pil_mps2.o
pil-sh: $(B)/pil-sh/artmouth-pil-sh.elf
$(B)/pil-sh/%.o: src/%.c $(HDRS) Makefile $(ID_STAMP) | $(B)/pil-sh
	$(CROSS)gcc $(COMMON) $(M7) -c $< -o $@
$(B)/pil-sh/pil_mps2.o: hal/pil_mps2.c $(HDRS) Makefile $(ID_STAMP) | $(B)/pil-sh
	$(CROSS)gcc $(COMMON) $(M7) -DAM_PIL_SEMIHOSTING=1 -c $< -o $@
$(B)/pil-sh/artmouth-pil-sh.elf: $(PILSH_OBJ) hal/mps2_an500.ld
	$(CROSS)gcc $(M7) $(M7LD) -T hal/mps2_an500.ld $(PILSH_OBJ) -lm -o $@.tmp
	mv -f $@.tmp $@

PILPOLL_OBJ := $(patsubst src/%.c,$(B)/pil-poll/%.o,$(CORE)) $(B)/pil-poll/pil_mps2.o
pil-poll: $(B)/pil-poll/artmouth-pil-poll.elf
$(B)/pil-poll/%.o: src/%.c $(HDRS) Makefile $(ID_STAMP) | $(B)/pil-poll
	$(CROSS)gcc $(COMMON) $(M7) -c $< -o $@
$(B)/pil-poll/pil_mps2.o: hal/pil_mps2.c $(HDRS) Makefile $(ID_STAMP) | $(B)/pil-poll
	$(CROSS)gcc $(COMMON) $(M7) -DAM_PIL_POLL=1 -c $< -o $@
$(B)/pil-poll/artmouth-pil-poll.elf: $(PILPOLL_OBJ) hal/mps2_an500.ld
	$(CROSS)gcc $(M7) $(M7LD) -T hal/mps2_an500.ld $(PILPOLL_OBJ) -lm -o $@.tmp
	mv -f $@.tmp $@

# ---- Nucleo-H743ZI (STM32H743ZI, 480 MHz Cortex-M7) ----
NUC_OBJ := $(patsubst src/%.c,$(B)/nucleo/%.o,$(CORE)) $(B)/nucleo/nucleo_h743.o
nucleo-h743: $(B)/nucleo/artmouth-nucleo-h743.elf
$(B)/nucleo/%.o: src/%.c $(HDRS) Makefile $(ID_STAMP) | $(B)/nucleo
	$(CROSS)gcc $(COMMON) $(M7) -c $< -o $@
$(B)/nucleo/nucleo_h743.o: hal/nucleo_h743.c $(HDRS) Makefile $(ID_STAMP) | $(B)/nucleo
	$(CROSS)gcc $(COMMON) $(M7) -c $< -o $@
$(B)/nucleo/artmouth-nucleo-h743.elf: $(NUC_OBJ) hal/stm32h743.ld
	$(CROSS)gcc $(M7) $(M7LD) -T hal/stm32h743.ld $(NUC_OBJ) -lm -o $@.tmp
	$(CROSS)objcopy -O binary $@.tmp $(B)/nucleo/artmouth-nucleo-h743.bin
	mv -f $@.tmp $@

# ---- host ----
host-lib: $(B)/host/libartmouth_fw.so
$(B)/host/libartmouth_fw.so: $(CORE) src/hostapi.c $(HDRS) Makefile $(ID_STAMP) | $(B)/host
	$(HOSTCC) $(COMMON) -fPIC -shared -fvisibility=hidden $(CORE) src/hostapi.c -lm -o $@.tmp
	mv -f $@.tmp $@

codec-test: $(B)/host/test_codec
host-tests: $(B)/host/test_codec
	$(B)/host/test_codec $(VECTORS)
$(B)/host/test_codec: tests/test_codec.c $(CORE) $(HDRS) Makefile $(ID_STAMP) | $(B)/host
	$(HOSTCC) $(WARN) $(MATH) -O2 -DAM_BUILD_ID='"$(BUILD_ID)"' tests/test_codec.c $(CORE) -lm -o $@.tmp
	mv -f $@.tmp $@

# the protocol engine under AddressSanitizer + UBSan, fed random and mutated frames
fuzz: $(B)/host/fuzz_app
	$(B)/host/fuzz_app 20000
$(B)/host/fuzz_app: tests/fuzz_app.c $(CORE) $(HDRS) Makefile $(ID_STAMP) | $(B)/host
	$(HOSTCC) $(WARN) $(MATH) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -DAM_BUILD_ID='"$(BUILD_ID)"' tests/fuzz_app.c $(CORE) -lm -o $@.tmp
	mv -f $@.tmp $@

# QEMU TCG plugin counting instructions (bench/bench_firmware.py)
plugin: $(B)/host/libinsn_count.so
$(B)/host/libinsn_count.so: tools/insn_count.c Makefile | $(B)/host
	$(HOSTCC) -std=c11 -Wall -Wextra -Werror -O2 -fPIC -shared -fvisibility=hidden $< -o $@.tmp
	mv -f $@.tmp $@

$(B)/pil $(B)/pil-sh $(B)/pil-poll $(B)/nucleo $(B)/host:
	mkdir -p $@

clean:
	rm -rf $(B)
