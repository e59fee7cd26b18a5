# No CAS: every aircraft always flies clear of conflict (steers to its destination).
name: nocas
_target_: dac.cas.base.no_cas
