# imuscope firmware: offline build with Debian's gcc-avr + avr-libc + arduino-core-avr, host tests with GoogleTest.
#   make            build build/imuscope.{elf,hex} (protocol v1) and build/imuscope_legacy.{elf,hex}, print size
#   make test       build and run the host unit tests
#   make clean
# Options: make BAUD=1000000, make AVR_DEFS="-DIMUSCOPE_SAMPLE_RATE_HZ=400" ...

ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR    := $(ARDUINO_DIR)/cores/arduino
VARIANT_DIR := $(ARDUINO_DIR)/variants/standard
WIRE_DIR    := $(ARDUINO_DIR)/libraries/Wire/src

SKETCH  := imuscope
SRC_DIR := $(SKETCH)/src
BUILD   := build

FLASH_MAX  := 32256
RAM_MAX    := 2048
BUDGET_PCT := 60

AVR_CC  := avr-gcc
AVR_CXX := avr-g++
AVR_AR  := avr-gcc-ar
AVR_OBJCOPY := avr-objcopy
AVR_SIZE := avr-size

BAUD ?=
AVR_DEFS ?=
MCU_FLAGS := -mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10819 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR
AVR_INC   := -I$(CORE_DIR) -I$(VARIANT_DIR) -I$(WIRE_DIR) -I$(WIRE_DIR)/utility
AVR_COMMON := $(MCU_FLAGS) $(AVR_INC) -Os -g -flto -ffunction-sections -fdata-sections -Wall \
              -DDECIMAL_DIG=__DECIMAL_DIG__ $(if $(BAUD),-DIMUSCOPE_BAUD=$(BAUD)UL) $(AVR_DEFS)
AVR_CFLAGS   := $(AVR_COMMON) -std=gnu11 -fno-fat-lto-objects
AVR_CXXFLAGS := $(AVR_COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics -Wno-error=narrowing
AVR_LDFLAGS  := $(MCU_FLAGS) -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections

# --- Arduino core + Wire as one archive (unused ISRs such as Tone's stay out) ---
CORE_C   := $(wildcard $(CORE_DIR)/*.c) $(WIRE_DIR)/utility/twi.c
CORE_CXX := $(wildcard $(CORE_DIR)/*.cpp) $(WIRE_DIR)/Wire.cpp
CORE_S   := $(wildcard $(CORE_DIR)/*.S)
CORE_OBJ := $(patsubst %,$(BUILD)/core/%.o,$(notdir $(CORE_C) $(CORE_CXX) $(CORE_S)))
vpath %.c   $(CORE_DIR) $(WIRE_DIR)/utility
vpath %.cpp $(CORE_DIR) $(WIRE_DIR)
vpath %.S   $(CORE_DIR)

SKETCH_SRC := $(wildcard $(SRC_DIR)/*.cpp)
SKETCH_HDR := $(wildcard $(SRC_DIR)/*.h) $(SKETCH)/config.h

.PHONY: all test clean size
all: $(BUILD)/imuscope.hex $(BUILD)/imuscope_legacy.hex size

$(BUILD)/core/%.c.o: %.c | $(BUILD)/core
	$(AVR_CC) -c $(AVR_CFLAGS) $< -o $@
$(BUILD)/core/%.cpp.o: %.cpp | $(BUILD)/core
	$(AVR_CXX) -c $(AVR_CXXFLAGS) $< -o $@
$(BUILD)/core/%.S.o: %.S | $(BUILD)/core
	$(AVR_CC) -c $(MCU_FLAGS) $(AVR_INC) -x assembler-with-cpp -flto $< -o $@
$(BUILD)/libcore.a: $(CORE_OBJ)
	rm -f $@ && $(AVR_AR) rcs $@ $^

# One ELF per mode. The .ino is compiled as C++ with Arduino.h included first, as the IDE does.
define firmware
$(BUILD)/$(1)/%.o: $(SRC_DIR)/%.cpp $(SKETCH_HDR) | $(BUILD)/$(1)
	$(AVR_CXX) -c $(AVR_CXXFLAGS) $(2) $$< -o $$@
$(BUILD)/$(1)/sketch.o: $(SKETCH)/$(SKETCH).ino $(SKETCH_HDR) | $(BUILD)/$(1)
	$(AVR_CXX) -c $(AVR_CXXFLAGS) $(2) -x c++ -include Arduino.h $$< -o $$@
$(BUILD)/$(1).elf: $(BUILD)/$(1)/sketch.o $(patsubst $(SRC_DIR)/%.cpp,$(BUILD)/$(1)/%.o,$(SKETCH_SRC)) $(BUILD)/libcore.a
	$(AVR_CC) $(AVR_LDFLAGS) -o $$@ $$(filter %.o,$$^) $(BUILD)/libcore.a -lm
$(BUILD)/$(1):
	mkdir -p $$@
endef
$(eval $(call firmware,imuscope,-DIMUSCOPE_LEGACY=0))
$(eval $(call firmware,imuscope_legacy,-DIMUSCOPE_LEGACY=1))

$(BUILD)/%.hex: $(BUILD)/%.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

$(BUILD)/core:
	mkdir -p $@

# Flash = .text + .data (initial values live in flash); RAM = .data + .bss (stack not included).
size: $(BUILD)/imuscope.elf $(BUILD)/imuscope_legacy.elf
	@for elf in $^; do \
	  $(AVR_SIZE) -A $$elf | awk -v elf=$$elf -v fmax=$(FLASH_MAX) -v rmax=$(RAM_MAX) -v pct=$(BUDGET_PCT) ' \
	    $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} \
	    END{f=t+d; r=d+b; \
	      printf "%-28s flash %6d / %d B (%4.1f %%)   RAM %5d / %d B (%4.1f %%)   [budget %d %%]\n", \
	             elf, f, fmax, 100*f/fmax, r, rmax, 100*r/rmax, pct; \
	      if (f > fmax*pct/100 || r > rmax*pct/100) { print "OVER BUDGET: " elf; exit 1 } }' || exit 1; \
	done

# --- host unit tests ---
HOST_CXX ?= g++
HOST_CXXFLAGS := -std=c++17 -O1 -g -Wall -Wextra -I$(SRC_DIR) -Itest \
                 -DGOLDEN_VECTORS_PATH=\"$(abspath protocol/golden_vectors.json)\"
HOST_SRC := $(filter-out $(SRC_DIR)/wire_bus.cpp $(SRC_DIR)/app_%.cpp,$(SKETCH_SRC))
TEST_SRC := $(wildcard test/*.cpp)
HOST_OBJ := $(patsubst $(SRC_DIR)/%.cpp,$(BUILD)/host/src_%.o,$(HOST_SRC)) $(patsubst test/%.cpp,$(BUILD)/host/test_%.o,$(TEST_SRC))
GTEST_LIBS := -lgtest -lgtest_main -pthread

$(BUILD)/host/src_%.o: $(SRC_DIR)/%.cpp $(SKETCH_HDR) | $(BUILD)/host
	$(HOST_CXX) -c $(HOST_CXXFLAGS) $< -o $@
$(BUILD)/host/test_%.o: test/%.cpp $(SKETCH_HDR) $(wildcard test/*.h) | $(BUILD)/host
	$(HOST_CXX) -c $(HOST_CXXFLAGS) $< -o $@
$(BUILD)/host/unit_tests: $(HOST_OBJ)
	$(HOST_CXX) -o $@ $^ $(GTEST_LIBS)
$(BUILD)/host:
	mkdir -p $@

test: $(BUILD)/host/unit_tests
	$(BUILD)/host/unit_tests

clean:
	rm -rf $(BUILD)

# Optional: build the sketch folder exactly as the Arduino IDE would (Debian's arduino-builder).
.PHONY: ide-check
ide-check:
	mkdir -p $(BUILD)/ide
	arduino-builder -compile -hardware /usr/share/arduino/hardware -tools /usr/share/arduino/hardware/tools \
	  -tools /usr/bin -fqbn arduino:avr:uno -build-path $(abspath $(BUILD)/ide) \
	  -prefs=compiler.cpp.extra_flags=-DDECIMAL_DIG=__DECIMAL_DIG__ -prefs=compiler.path=/usr/bin/ \
	  $(abspath $(SKETCH)/$(SKETCH).ino)

# --- simavr harness (sim/): build/imuscope_sim + a fast-baud firmware variant for it ---
#   make sim          build/imuscope_sim, build/imuscope.elf, build/imuscope_$(SIM_FAST_BAUD).elf
#   make sim-check    run sim/check_sim.py (decodes the frames, checks determinism)
HOST_CC ?= gcc
SIM_FAST_BAUD ?= 1000000
SIM_SRC := $(wildcard sim/*.c)
SIM_HDR := $(wildcard sim/*.h)
.PHONY: sim sim-check
sim: $(BUILD)/imuscope_sim $(BUILD)/imuscope.elf $(BUILD)/imuscope_$(SIM_FAST_BAUD).elf
$(BUILD)/imuscope_sim: $(SIM_SRC) $(SIM_HDR)
	mkdir -p $(BUILD)
	$(HOST_CC) -std=gnu11 -O2 -g -Wall -Wextra -o $@ $(SIM_SRC) -lsimavr -lelf -lutil -lm
$(BUILD)/imuscope_$(SIM_FAST_BAUD).elf: $(SKETCH_SRC) $(SKETCH_HDR) $(SKETCH)/$(SKETCH).ino
	$(MAKE) --no-print-directory BUILD=$(BUILD)/baud$(SIM_FAST_BAUD) BAUD=$(SIM_FAST_BAUD) $(BUILD)/baud$(SIM_FAST_BAUD)/imuscope.elf
	cp $(BUILD)/baud$(SIM_FAST_BAUD)/imuscope.elf $@
sim-check: sim
	python3 sim/check_sim.py --sim $(BUILD)/imuscope_sim

# --- flashing a board, and the simulated board that proves it (sim/README.md, "Flashing") ---
#   make flash [PORT=/dev/ttyACM0] [LEGACY=1] [BAUD=N]   python -m gateway flash: build, avrdude, read INFO
#   make sim-boot     build/imuscope_sim (with --boot) + the UNO's Optiboot, built from Debian's source
# Debian's prebuilt optiboot_atmega328.hex (arduino-core-avr 1.8.7+dfsg-1~deb12u1) is 532 bytes: it runs past
# the 512-byte boot section (code at 0x8000-0x8013, beyond the flash) and its version word overwrites an
# instruction of watchdogConfig(). The same source built with these flags is 494 bytes and fits.
OPTIBOOT_SRC ?= $(ARDUINO_DIR)/bootloaders/optiboot
OPTIBOOT_FLAGS := -Os -fno-inline-small-functions -fno-split-wide-types -mshort-calls \
                  -fno-inline -fno-tree-loop-optimize -fno-move-loop-invariants
OPTIBOOT_HEX := $(BUILD)/optiboot/optiboot_atmega328.hex
PYTHON_FOR_FLASH := $(if $(wildcard ../.venv/bin/python),.venv/bin/python,python3)
.PHONY: sim-boot flash
sim-boot: $(BUILD)/imuscope_sim $(OPTIBOOT_HEX) $(BUILD)/imuscope.hex $(BUILD)/imuscope_legacy.hex
$(OPTIBOOT_HEX): $(OPTIBOOT_SRC)/optiboot.c $(OPTIBOOT_SRC)/Makefile
	rm -rf $(BUILD)/optiboot && mkdir -p $(BUILD)/optiboot
	cp $(OPTIBOOT_SRC)/*.c $(OPTIBOOT_SRC)/*.h $(OPTIBOOT_SRC)/Makefile $(BUILD)/optiboot/
	$(MAKE) --no-print-directory -s -C $(BUILD)/optiboot atmega328 OPTIMIZE="$(OPTIBOOT_FLAGS)" >/dev/null
flash:
	cd .. && $(PYTHON_FOR_FLASH) -m gateway flash $(if $(PORT),--port $(PORT)) $(if $(LEGACY),--legacy) \
	  $(if $(BAUD),--baud $(BAUD))
