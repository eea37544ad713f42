<mujoco><include file="model.xml"/></mujoco>
