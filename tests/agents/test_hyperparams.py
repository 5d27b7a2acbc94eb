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
