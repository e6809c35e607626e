# The C99 reference rig: `make` builds ./ckcm_rig with the system C compiler.
CC ?= cc
CFLAGS ?= -std=c99 -Wall -Wextra -Werror -pedantic -O2
OUT ?= .

all: $(OUT)/ckcm_rig

$(OUT)/ckcm_rig: ckcm_rig.c rig_core.c rig_core.h
	mkdir -p $(OUT)
	$(CC) $(CFLAGS) -o $@ ckcm_rig.c rig_core.c -lm

clean:
	rm -f $(OUT)/ckcm_rig

.PHONY: all clean
