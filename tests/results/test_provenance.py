"""A results row's machine tells CPU generations apart (rtmr.provenance), and a footer says which rows ran where."""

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


def test_a_footer_names_each_machines_seeds_or_where_one_seed_spans_two_its_methods():
    import pandas as pd

    from rtmr.results.select import machines
    from rtmr.testing.runs import results_row

    zen2, zen5 = "AMD EPYC, 2 cores", "AMD EPYC (family 26 model 2, AVX-512), 2 cores"
    one = pd.DataFrame([results_row("freeze", s, machine=zen2) for s in (0, 1)])
    assert machines(one) == zen2
    by_seed = pd.DataFrame([results_row("freeze", 0, machine=zen2), results_row("freeze", 1, machine=zen5)])
    assert machines(by_seed) == f"{zen2} (seeds 0); {zen5} (seeds 1)"
    shared = pd.DataFrame([results_row("freeze", 0, machine=zen2), results_row("fixed-clock-20", 0, machine=zen5),
                           results_row("avoid", 0, machine=zen5)])
    assert machines(shared) == f"{zen2} (freeze 0); {zen5} (avoid 0; fixed-clock-20 0)"
