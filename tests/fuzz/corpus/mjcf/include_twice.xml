<mujoco><worldbody><include file="part.xml"/><include file="part.xml"/></worldbody></mujoco>
