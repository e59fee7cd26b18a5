"""The collision-avoidance systems: one interface and the registry of `conf/cas/*.yaml`
factories with No CAS and the table CAS (`base`), MVP and its compiled step (`mvp`,
`kernels_mvp`), and the intruder encodings the corrected CAS read (`encoding`). The corrected
CAS itself is `dac.correction.policy`.
"""
