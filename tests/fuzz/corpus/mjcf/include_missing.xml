<mujoco><include file="missing.xml"/><include/></mujoco>
