<robot><include file="missing.xml"/></robot>
