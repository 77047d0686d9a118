# Plain-C tests of the generated rigid-impact steps against the golden vectors (tests/data/cstep/).
#   make [BUILD=dir] check              every build: plain, ASan+UBSan, and valgrind when installed
#   make check-embedded_f32-plain       one build, one variant (variants: plain fine asan valgrind)
#   check-<build>-fine runs the rigid reference at H_FINE = 1e-4 s: the float builds must converge below 1 ms too
#   (a float chatter once went on for thousands of calls at h <= 3e-4 s instead of coming to rest)
# Tolerances (stated in bench/CSTEP_RESULTS.md):
#   rigid reference, double: impact times 1e-6 s, energy after each impact 1e-6 J (the issue's targets);
#   rigid reference, float:  2e-5 s and 2e-6 J -- a float angle near 1 rad is resolved to 6e-8 rad and the
#     energy (~0.1 J) to ~1e-8 J, and 2000 steps of rounding walk to ~1e-6 in both (measured: 1.2e-6 s, 2.3e-7 J);
#   compliant k = 1e12 reference (the physical one): 2e-5 s and 2e-6 J in both types -- the rigid limit itself
#     differs from it by up to 4.8e-6 s and 8.5e-7 J on these cases (the contact lasts ~1e-8 s per impact and
#     the compliant sticking switch removes a little energy).
# Impacts closing faster than VMIN = 0.05 rad/s are compared (0.1 rad/s against the compliant run, whose
# slowest contacts are below its impact finder's resolution).
CC ?= cc
BUILD ?= build
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
GEN := $(ROOT)/generated
DATA := $(ROOT)/tests/data/cstep
SRC := $(ROOT)/tests/cstep/test_step.c
CFLAGS_COMMON := -std=c99 -O2 -g -Wall -Wextra -Werror -pedantic -Wshadow -Wdouble-promotion
ASAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
VALGRIND ?= valgrind
H ?= 1e-3
H_FINE ?= 1e-4

TOL_double := 1e-6 1e-6
TOL_float := 2e-5 2e-6
TOL_COMPLIANT := 2e-5 2e-6

# name scene-folder MACRO scalar inputs
BUILDS := embedded embedded_f32 paper paper_f32
embedded_ARGS := embedded EMBEDDED double 2
embedded_f32_ARGS := embedded EMBEDDED_F32 float 2
paper_ARGS := paper PAPER double 0
paper_f32_ARGS := paper PAPER_F32 float 0

arg = $(word $(1),$($(2)_ARGS))
inputs_flag = $(if $(filter 0,$(call arg,4,$(1))),,-DSTEP_INPUTS=$(call arg,4,$(1)))
defs = -I$(GEN)/$(call arg,1,$(1)) -DSTEP_H='"$(1)_step.h"' -DPREFIX=$(1) -DPREFIX_MACRO=$(call arg,2,$(1)) \
       -DSCALAR=$(call arg,3,$(1)) $(call inputs_flag,$(1))

.PHONY: check $(foreach b,$(BUILDS),check-$(b)-plain check-$(b)-fine check-$(b)-asan check-$(b)-valgrind)

check: $(foreach b,$(BUILDS),check-$(b)-plain check-$(b)-fine check-$(b)-asan check-$(b)-valgrind)

$(BUILD):
	mkdir -p $@

define build_rules
$(BUILD)/test_$(1): $(SRC) $(GEN)/$(call arg,1,$(1))/$(1)_step.c $(GEN)/$(call arg,1,$(1))/$(1)_step.h | $(BUILD)
	$(CC) $(CFLAGS_COMMON) $(call defs,$(1)) $(SRC) $(GEN)/$(call arg,1,$(1))/$(1)_step.c -lm -o $$@
$(BUILD)/test_$(1)_asan: $(SRC) $(GEN)/$(call arg,1,$(1))/$(1)_step.c $(GEN)/$(call arg,1,$(1))/$(1)_step.h | $(BUILD)
	$(CC) $(CFLAGS_COMMON) $(ASAN) $(call defs,$(1)) $(SRC) $(GEN)/$(call arg,1,$(1))/$(1)_step.c -lm -o $$@
check-$(1)-plain: $(BUILD)/test_$(1)
	$$< $(DATA)/rigid.txt $(H) $(TOL_$(call arg,3,$(1))) 0.05
	$$< $(DATA)/compliant.txt $(H) $(TOL_COMPLIANT) 0.1
check-$(1)-fine: $(BUILD)/test_$(1)
	$$< $(DATA)/rigid.txt $(H_FINE) $(TOL_$(call arg,3,$(1))) 0.05
check-$(1)-asan: $(BUILD)/test_$(1)_asan
	$$< $(DATA)/rigid.txt $(H) $(TOL_$(call arg,3,$(1))) 0.05
	$$< $(DATA)/compliant.txt $(H) $(TOL_COMPLIANT) 0.1
check-$(1)-valgrind: $(BUILD)/test_$(1)
	$(VALGRIND) -q --error-exitcode=3 --leak-check=full $$< $(DATA)/rigid.txt $(H) $(TOL_$(call arg,3,$(1))) 0.05
endef
$(foreach b,$(BUILDS),$(eval $(call build_rules,$(b))))
