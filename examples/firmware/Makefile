# The firmware example: host build, Cortex-M4F firmware (boots under qemu-system-arm), size, stack, soft-float
# check, qemu-arm instruction count.
#   make host   build and run on this machine
#   make m4     cross-compile for a Cortex-M4F (arm-none-eabi-gcc): the bootable firmware_m4.elf (vector table
#               and start-up code in startup.c, memory map mps2_an386.ld); report size and stack (the frames in
#               step_m4.su, the call graph with them in step_m4.ci), check no double soft-float routine is
#               called (no __aeabi_d* symbol in the step's object)
#   make qemu   boot firmware_m4.elf on the MPS2 AN386 board (Cortex-M4F) under qemu-system-arm: the 1 kHz
#               loop on SysTick, its report through semihosting, qemu's exit status the firmware's
#   make count  instructions of the worst and a free-flight 1 ms step under qemu-arm (if installed)
BUILD ?= build
GEN := ../../generated/embedded
CC ?= cc
ARMCC ?= arm-none-eabi-gcc
QEMU ?= qemu-system-arm
# -icount shift=0: the emulated clock advances 1 ns per instruction, so that SysTick's 1 ms is a fixed amount of
# work (the run is the same on a loaded machine) and sleep=off skips the idle time in wfi at once
QEMU_FLAGS ?= -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
    -semihosting-config enable=on,target=native -icount shift=0,sleep=off
QEMU_TIMEOUT ?= 120
M4 := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
CFLAGS := -std=c99 -O2 -Wall -Wextra -Werror -Wdouble-promotion -I$(GEN)
# firmware.c's options, e.g. DEFS="-DTICKS=100 -DBROKEN_ENCODER_AT=50" (see its head)
DEFS ?=
STEP := $(GEN)/embedded_f32_step.c

.PHONY: host m4 qemu count
$(BUILD):
	mkdir -p $@

host: | $(BUILD)
	$(CC) $(CFLAGS) $(DEFS) -DHOST firmware.c $(STEP) -lm -o $(BUILD)/firmware_host
	$(BUILD)/firmware_host; status=$$?; echo "host: exit status $$status"; exit $$status

m4: | $(BUILD)
	$(ARMCC) $(M4) $(CFLAGS) -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su -c $(STEP) \
	    -o $(BUILD)/step_m4.o
	$(ARMCC) $(M4) $(CFLAGS) -ffunction-sections -fdata-sections -fstack-usage $(DEFS) -c firmware.c -o $(BUILD)/firmware_m4.o
	$(ARMCC) $(M4) $(CFLAGS) -ffunction-sections -fdata-sections -c startup.c -o $(BUILD)/startup_m4.o
	$(ARMCC) $(M4) -nostartfiles -T mps2_an386.ld -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs \
	    $(BUILD)/startup_m4.o $(BUILD)/firmware_m4.o $(BUILD)/step_m4.o -lm -o $(BUILD)/firmware_m4.elf
	arm-none-eabi-size $(BUILD)/step_m4.o $(BUILD)/firmware_m4.elf
	cat $(BUILD)/step_m4.su
	@if arm-none-eabi-nm $(BUILD)/step_m4.o | grep -q '__aeabi_d'; then \
	    echo "FAIL: the float step calls double soft-float routines"; exit 1; else echo "no __aeabi_d* symbols"; fi
	@if arm-none-eabi-nm $(BUILD)/firmware_m4.elf | grep -q ' T SysTick_Handler$$'; then \
	    echo "SysTick_Handler in the vector table"; else echo "FAIL: no SysTick_Handler"; exit 1; fi

# qemu writes the semihosting output to its stderr; timeout's status 124: the firmware did not exit in time
qemu: m4
	timeout $(QEMU_TIMEOUT) $(QEMU) $(QEMU_FLAGS) -kernel $(BUILD)/firmware_m4.elf 2>&1; status=$$?; \
	    echo "qemu: exit status $$status"; exit $$status

count: | $(BUILD)
	for v in "0 0" "1 0" "1 1"; do set -- $$v; \
	    $(ARMCC) $(M4) -std=c99 -O2 -I$(GEN) -DCALLS=$$1 -DFREE_FLIGHT=$$2 -nostartfiles -static count_m4.c $(STEP) -lm \
	        -o $(BUILD)/count_$$1$$2.elf || exit 1; \
	    qemu-arm -cpu max -singlestep -d exec,nochain -D $(BUILD)/trace_$$1$$2.log $(BUILD)/count_$$1$$2.elf; \
	    echo "calls=$$1 free_flight=$$2 events=$$? instructions=$$(grep -c Trace $(BUILD)/trace_$$1$$2.log)"; \
	done
