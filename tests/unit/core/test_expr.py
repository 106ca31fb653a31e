import math

import numpy as np
import pytest

from swarm.core.expr import ExprError, compile_expr

T = np.linspace(0.0, 200.0, 41)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("t/10", T / 10),
        ("-t/10", -T / 10),
        ("+t", T),
        ("2*sin(t/13)**2 + t/20", 2 * np.sin(T / 13) ** 2 + T / 20),
        ("0.25*sin(t/13)**2 - t/750", 0.25 * np.sin(T / 13) ** 2 - T / 750),
        ("-sin(t/19) - t/11", -np.sin(T / 19) - T / 11),
        ("cos(t/20)", np.cos(T / 20)),
        ("0*t", np.zeros_like(T)),
        ("3", np.full_like(T, 3.0)),
        ("pi*t", math.pi * T),
        (
            "sqrt(abs(t - 50)) + exp(-t) + log(t + 1) + tan(t/1000)",
            np.sqrt(np.abs(T - 50)) + np.exp(-T) + np.log(T + 1) + np.tan(T / 1000),
        ),
        ("(t - 1) * (t + 1)", (T - 1) * (T + 1)),
        ("2**3", np.full_like(T, 8.0)),
        ("(t + 1)**-1.5", (T + 1) ** -1.5),
    ],
)
def test_valid_expressions_match_numpy(text, expected):
    with np.errstate(all="ignore"):
        result = compile_expr(text)(T)
    assert result.shape == T.shape
    np.testing.assert_allclose(np.nan_to_num(result), np.nan_to_num(expected), rtol=1e-12, atol=1e-12)


def test_scalar_and_array_inputs():
    f = compile_expr("t/2")
    assert f(np.array(4.0)) == pytest.approx(2.0)
    assert f(np.array([[2.0, 4.0]])).shape == (1, 2)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("__import__('os')", "unknown function '__import__'"),
        ("__import__('os').system('true')", "only plain function calls"),
        ("t.real", "attribute"),
        ("(1).__class__", "attribute"),
        ("os", "unknown name 'os'"),
        ("x + 1", "unknown name 'x'"),
        ("e", "unknown name 'e'"),
        ("t**1000", "exponent"),
        ("9**9**9", "exponent"),
        ("2**(2**9)", "exponent"),
        ("t**-100", "exponent"),
        ("lambda: 1", "lambda"),
        ("[t][0]", "subscripts"),
        ("[t]", "List is not allowed"),
        ("'abc'", "only numbers"),
        ("True", "only numbers"),
        ("1j", "only numbers"),
        ("sin(t, t)", "exactly one argument"),
        ("sin(x=t)", "exactly one argument"),
        ("sin(*t)", "exactly one argument"),
        ("t < 1", "Compare"),
        ("t and 1", "BoolOp"),
        ("t % 2", "Mod"),
        ("t // 2", "FloorDiv"),
        ("1 if t else 0", "IfExp"),
        ("(lambda q: q)(t)", "only plain function calls"),
        ("t := 1", "syntax error"),
        ("", "empty"),
        ("   ", "empty"),
        ("t +", "syntax error"),
        ("1" * 400 + "0" * 2, "too large"),
        ("t" + "+t" * 600, "characters long"),
        ("+".join(["t"] * 150), "syntax nodes"),
    ],
)
def test_rejected_expressions(text, fragment):
    with pytest.raises(ExprError) as info:
        compile_expr(text)
    message = str(info.value)
    assert fragment in message
    assert "\n" not in message


def test_non_string_rejected():
    with pytest.raises(ExprError, match="expected a string"):
        compile_expr(12)  # type: ignore[arg-type]
