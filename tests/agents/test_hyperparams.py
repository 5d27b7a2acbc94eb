import pytest

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams


def test_table_i_values_are_the_papers():
    assert (TABLE_I.gamma, TABLE_I.buffer_size, TABLE_I.batch_size, TABLE_I.learning_rate,
            TABLE_I.epsilon, TABLE_I.target_update) == (0.9, 2000, 32, 1e-3, 0.1, 1000)


@pytest.mark.parametrize("field,value", [
    ("gamma", 1.0), ("gamma", -0.1), ("buffer_size", 0), ("batch_size", 2.5),
    ("learning_rate", 0.0), ("epsilon", 1.5), ("hidden", ()), ("hidden", (256, 0)),
    ("loss", "l1"), ("learning_starts", -1), ("target_update", True),
])
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        TABLE_I.replace(**{field: value})


def test_batch_larger_than_memory_is_refused():
    with pytest.raises(ValueError, match="batch_size"):
        TABLE_I.replace(buffer_size=16, batch_size=32)


def test_unknown_field_is_refused():
    with pytest.raises(ValueError, match="unknown hyperparameter"):
        TABLE_I.replace(gama=0.9)


def test_dict_round_trip():
    h = TABLE_I.replace(hidden=(64, 32), learning_starts=10)
    assert Hyperparams.from_dict(h.to_dict()) == h
    with pytest.raises(ValueError, match="unknown"):
        Hyperparams.from_dict({**h.to_dict(), "bogus": 1})


@pytest.mark.parametrize("field,value,allowed", [
    ("learning_rate", "fast", "finite number > 0"),  # was a TypeError from `"fast" > 0`
    ("gamma", "0.9", "finite number in [0.0, 1.0)"),
    ("max_grad_norm", None, "finite number > 0"),
    ("updates_per_transition", float("inf"), "finite number > 0"),  # was an endless loop
    ("learning_rate", float("inf"), "finite number > 0"),
    ("a2c_ent_coef", [0.01], "finite number >= 0"),
])
def test_values_of_a_wrong_type_name_the_field_the_value_and_what_is_allowed(field, value,
                                                                              allowed):
    with pytest.raises(ValueError) as err:
        TABLE_I.replace(**{field: value})
    msg = str(err.value)
    assert f"{field}={value!r}" in msg and allowed in msg, msg


def test_hidden_from_json_must_be_a_list():
    with pytest.raises(ValueError, match=r"run\.json: hyperparameter hidden=5: must be a "
                                         r"non-empty list"):
        Hyperparams.from_dict({"hidden": 5}, source="run.json")  # was a TypeError
