"""The stack notation of Sec. III-B: "/" strict levels, "+" soft sums, optional parentheses."""

import pytest

from bench.controller.stack import Stack, StackError, parse_stack
from bench.errors import BenchError

pytestmark = pytest.mark.unit

S1 = "(l_foot + r_foot + head + waist) / (l_hand + r_hand + com)"


def test_paper_stack_s1():
    stack = parse_stack(S1)
    assert stack.levels == (("l_foot", "r_foot", "head", "waist"), ("l_hand", "r_hand", "com"))
    assert stack.tasks == ("l_foot", "r_foot", "head", "waist", "l_hand", "r_hand", "com")


@pytest.mark.parametrize(
    "expr, levels",
    [
        ("l_foot + r_foot / com / posture", (("l_foot", "r_foot"), ("com",), ("posture",))),
        ("com", (("com",),)),
        ("(com)", (("com",),)),
        ("  a+b/c  ", (("a", "b"), ("c",))),
        ("(a + b) / c + d / (e)", (("a", "b"), ("c", "d"), ("e",))),
        ("( a + b )/( c )", (("a", "b"), ("c",))),
    ],
)
def test_parse(expr, levels):
    assert parse_stack(expr).levels == levels


def test_str_round_trips():
    stack = parse_stack("a + b / c")
    assert str(stack) == "(a + b) / (c)"
    assert parse_stack(str(stack)) == stack


def test_stack_is_frozen_and_hashable():
    stack = parse_stack(S1)
    assert isinstance(stack, Stack) and hash(stack) == hash(parse_stack(S1))
    with pytest.raises(AttributeError):
        stack.levels = ()  # type: ignore[misc]


def test_known_names_accepted():
    known = {"l_foot", "r_foot", "head", "waist", "l_hand", "r_hand", "com", "posture"}
    assert parse_stack(S1, known=known).tasks[-1] == "com"


@pytest.mark.parametrize(
    "expr, what",
    [
        ("", "empty expression"),
        ("   ", "empty expression"),
        ("a / / b", "level 2 is empty"),
        ("a /", "level 2 is empty"),
        ("/ a", "level 1 is empty"),
        ("()", "level 1 is empty"),
        ("a + + b", "empty task name"),
        ("a +", "empty task name"),
        ("(a + b", "unbalanced parentheses"),
        ("a + b)", "unbalanced parentheses"),
        ("((a + b))", "nested parentheses"),
        ("(a / b)", "inside parentheses"),
        ("(a + b) + c", "parentheses must enclose a whole level"),
        ("(a) + (b)", "parentheses must enclose a whole level"),
        ("a + l-hand", "'l-hand' in level 1 is not an identifier"),
        ("a b / c", "'a b' in level 1 is not an identifier"),
        ("2com", "not an identifier"),
        ("a + b / a", "task 'a' appears more than once"),
    ],
)
def test_errors(expr, what):
    with pytest.raises(StackError) as info:
        parse_stack(expr)
    message = str(info.value)
    assert what in message
    assert repr(expr) in message and "\n" not in message


def test_unknown_task_lists_known_ones():
    with pytest.raises(StackError) as info:
        parse_stack("l_foot / elbow", known=["l_foot", "com"])
    message = str(info.value)
    assert "unknown task 'elbow'" in message and "known tasks: com, l_foot" in message


def test_stack_error_is_a_bench_error():
    assert issubclass(StackError, BenchError)
