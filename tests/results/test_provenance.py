"""A results row's machine tells CPU generations apart (rtmr.provenance)."""

from rtmr.provenance import cpu_label

ZEN2 = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 23
model\t\t: 49
model name\t: AMD EPYC
flags\t\t: fpu sse sse2 avx avx2 fma

processor\t: 1
cpu family\t: 99
model name\t: not the first processor
"""
ZEN5 = ZEN2.replace("23", "26", 1).replace("49", "2", 1).replace("avx2 fma", "avx2 avx512f avx512vl fma", 1)


def test_two_generations_under_one_model_name_get_two_labels():
    assert cpu_label(ZEN2, 2) == "AMD EPYC (family 23 model 49, AVX2), 2 cores"
    assert cpu_label(ZEN5, 2) == "AMD EPYC (family 26 model 2, AVX-512), 2 cores"


def test_an_arm_cpu_and_an_unreadable_cpuinfo_still_get_a_name():
    arm = "processor\t: 0\nFeatures\t: fp asimd evtstrm\nCPU implementer\t: 0x41\n"
    assert cpu_label(arm, 4, "aarch64") == "aarch64 (NEON), 4 cores"
    assert cpu_label("", 2, "x86_64") == "x86_64, 2 cores"

