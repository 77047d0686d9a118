# The firmware example: host build, Cortex-M4F cross build, size, stack, soft-float check, qemu count.
#   make host   build and run on this machine
#   make m4     cross-compile for a Cortex-M4F (arm-none-eabi-gcc), report size and stack, check no double
#               soft-float routine is called (no __aeabi_d* symbol in the step's object)
#   make count  instructions of the worst and a free-flight 1 ms step under qemu-arm (if installed)
BUILD ?= build
GEN := ../../generated/embedded
CC ?= cc
ARMCC ?= arm-none-eabi-gcc
M4 := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
CFLAGS := -std=c99 -O2 -Wall -Wextra -Werror -Wdouble-promotion -I$(GEN)
STEP := $(GEN)/embedded_f32_step.c

.PHONY: host m4 count
$(BUILD):
	mkdir -p $@

host: | $(BUILD)
	$(CC) $(CFLAGS) -DHOST firmware.c $(STEP) -lm -o $(BUILD)/firmware_host
	$(BUILD)/firmware_host

m4: | $(BUILD)
	$(ARMCC) $(M4) $(CFLAGS) -ffunction-sections -fdata-sections -fstack-usage -c $(STEP) -o $(BUILD)/step_m4.o
	$(ARMCC) $(M4) $(CFLAGS) -ffunction-sections -fdata-sections -fstack-usage -c firmware.c -o $(BUILD)/firmware_m4.o
	$(ARMCC) $(M4) -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs $(BUILD)/firmware_m4.o \
	    $(BUILD)/step_m4.o -lm -o $(BUILD)/firmware_m4.elf
	arm-none-eabi-size $(BUILD)/step_m4.o $(BUILD)/firmware_m4.elf
	cat $(BUILD)/step_m4.su
	@if arm-none-eabi-nm $(BUILD)/step_m4.o | grep -q '__aeabi_d'; then \
	    echo "FAIL: the float step calls double soft-float routines"; exit 1; else echo "no __aeabi_d* symbols"; fi

count: | $(BUILD)
	for v in "0 0" "1 0" "1 1"; do set -- $$v; \
	    $(ARMCC) $(M4) -std=c99 -O2 -I$(GEN) -DCALLS=$$1 -DFREE_FLIGHT=$$2 -nostartfiles -static count_m4.c $(STEP) -lm \
	        -o $(BUILD)/count_$$1$$2.elf || exit 1; \
	    qemu-arm -cpu max -singlestep -d exec,nochain -D $(BUILD)/trace_$$1$$2.log $(BUILD)/count_$$1$$2.elf; \
	    echo "calls=$$1 free_flight=$$2 events=$$? instructions=$$(grep -c Trace $(BUILD)/trace_$$1$$2.log)"; \
	done
