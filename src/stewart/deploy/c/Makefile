# Build the exported stewart controller: `make` (this machine), `make CC=aarch64-linux-gnu-gcc` (a cross build).
# STEWART_CFLAGS are always used: without contraction into fused multiply-adds (which ARM compilers do by default)
# the numbers are the simulator's, rounding for rounding.
CC ?= cc
AR ?= ar
CFLAGS ?= -O2 -Wall -Wextra
STEWART_CFLAGS = -std=c99 -ffp-contract=off -fno-fast-math -fPIC
OBJECTS = stewart_law.o stewart_reference.o stewart_controller.o stewart_config.o

all: libstewart_controller.a stewart_replay

libstewart_controller.a: $(OBJECTS)
	$(AR) rcs $@ $(OBJECTS)

# `make shared`: the library as a shared object, for a host that loads it (stewart sil --library, ctypes, cffi)
shared: libstewart_controller.so

libstewart_controller.so: $(OBJECTS)
	$(CC) $(CFLAGS) $(STEWART_CFLAGS) $(LDFLAGS) -shared -o $@ $(OBJECTS) -lm

stewart_replay: stewart_replay.o libstewart_controller.a
	$(CC) $(CFLAGS) $(STEWART_CFLAGS) $(LDFLAGS) -o $@ stewart_replay.o libstewart_controller.a -lm

%.o: %.c stewart_layout.h stewart_law.h stewart_controller.h
	$(CC) $(CFLAGS) $(STEWART_CFLAGS) -c $< -o $@

clean:
	rm -f $(OBJECTS) stewart_replay.o libstewart_controller.a libstewart_controller.so stewart_replay

.PHONY: all shared clean
