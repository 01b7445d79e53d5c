"""The paper's five scenarios (shipped in the wheel as ``greedy_perspectives.scenarios``)."""
