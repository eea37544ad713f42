<mujoco><include file="back.xml"/></mujoco>
