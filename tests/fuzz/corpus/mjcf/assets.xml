<mujoco><compiler meshdir="/abs" texturedir="t" strippath="true"/><asset><mesh/><hfield file=""/><texture fileup="u.png" file="a/b.png"/><skin file="s.skn"/></asset></mujoco>
