import rmp
def test_import():
    assert rmp.__version__
