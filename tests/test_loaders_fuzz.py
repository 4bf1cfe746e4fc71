"""Random text into the loaders: they raise only the project's own InputError, never anything else."""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hem_cli.errors import InputError
from hem_cli.params import parse_params_text
from hem_cli.tables import read_table

KEYS = ["schema", "mount", "rubber", "chamber", "C1", "Ap", "value", "unit", "ogden", "mu", "alpha", "decoupler",
        "contact", "E", "provenance", "stderr", ":", "-", "{", "}", "[", "]", ",", "\n", "  ", "mm^5/N", "1e5", "abc",
        "!!python/object", "&a", "*a", "'", '"', "#", "null", "~", "yes", "2001-01-01", "0x1F", ".inf"]
CSV_BITS = ["stretch", "stress [MPa]", "force", "displacement [mm]", ",", "\n", "#", "1.5", "-2", "nan", "inf", "abc",
            "[", "]", "_MPa", '"', "  ", "1e400", "\t", ";", "0"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(KEYS) | st.text(max_size=5), max_size=40).map("".join))
def test_params_loader_raises_only_input_errors(text):
    try:
        parse_params_text(text, source="fuzz.yaml")
    except InputError:
        pass


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.sampled_from(CSV_BITS) | st.text(max_size=4), max_size=40).map("".join))
def test_table_loader_raises_only_input_errors(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass") if False else path.write_bytes(text.encode("utf-8", "replace"))
    try:
        table = read_table(path)
        for name in ("stretch", "stress", "force", "displacement"):
            table.get(name)
    except InputError:
        pass
